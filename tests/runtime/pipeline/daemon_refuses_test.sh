#!/usr/bin/env bash
# voxtrav refuses to start, before touching DDS, with a precise message for: no model, a missing
# model file, a corrupt one (checksum), a truncated one, a model of another resolution, and bad
# configuration files (unknown key, wrong type, YAML syntax, wrong list length). The shipped
# configuration with a good model passes --check-config.
# Usage: daemon_refuses_test.sh VOXTRAV VOXTRAV_MODEL SHIPPED_CONFIG
set -euo pipefail
voxtrav="$1"; model_tool="$2"; shipped="$3"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
"$model_tool" generate "$out/good.vxw" >/dev/null
failures=0

# expect_refusal NAME EXPECTED_SUBSTRING ARGS...: exit 1 within 20 s, message on stderr.
expect_refusal() {
  local name="$1" want="$2"; shift 2
  local rc=0
  timeout 20 "$voxtrav" "$@" >"$out/$name.out" 2>"$out/$name.err" || rc=$?
  if [[ $rc -ne 1 ]]; then
    echo "FAIL $name: exit $rc, expected 1"; cat "$out/$name.out" "$out/$name.err"; failures=1; return
  fi
  if ! grep -qF -- "$want" "$out/$name.err"; then
    echo "FAIL $name: stderr lacks '$want':"; cat "$out/$name.err"; failures=1; return
  fi
  echo "ok   $name: $(tr -d '\n' <"$out/$name.err")"
}

expect_refusal no_model "no model file: set model.path in the configuration or pass --model FILE" \
  --config "$shipped"
expect_refusal missing_model "cannot open model file '$out/none.vxw'" --config "$shipped" \
  --model "$out/none.vxw"
cp "$out/good.vxw" "$out/corrupt.vxw"
printf '\xff\xff\xff\xff' | dd of="$out/corrupt.vxw" bs=1 seek=100000 conv=notrunc 2>/dev/null
expect_refusal corrupt_model "checksum mismatch" --config "$shipped" --model "$out/corrupt.vxw"
head -c 3000 "$out/good.vxw" >"$out/truncated.vxw"
expect_refusal truncated_model "outside 64..min(16777216, file size 3000)" --config "$shipped" \
  --model "$out/truncated.vxw"
printf 'map:\n  resolution_m: 0.05\n' >"$out/res.yaml"
expect_refusal resolution_mismatch "arch.input.resolution_m is 0.1 m, map.resolution_m is 0.05 m" \
  --config "$out/res.yaml" --model "$out/good.vxw"
# Even without --check-config (the daemon proper) a bad model stops it.
expect_refusal corrupt_model_daemon "refusing to start" --config "$shipped" --model "$out/corrupt.vxw" \
  --domain 72 --duration 5

printf 'map:\n  resolutoin_m: 0.1\n' >"$out/key.yaml"
expect_refusal unknown_key "unknown key map.resolutoin_m (line 2)" --config "$out/key.yaml" --check-config
printf 'map:\n  threads: two\n' >"$out/type.yaml"
expect_refusal wrong_type "map.threads (line 2): cannot read 'two' as an integer" --config "$out/type.yaml"
printf 'map: [\n' >"$out/syntax.yaml"
expect_refusal yaml_syntax "YAML error at line" --config "$out/syntax.yaml"
printf 'sensors:\n  - name: a\n    topic: /a\n    frame_id: a\n    translation: [0, 0]\n    rotation_xyzw: [0, 0, 0, 1]\n' >"$out/vec.yaml"
expect_refusal short_translation "sensors[0].translation (line 5): expected a list of 3 numbers" \
  --config "$out/vec.yaml"
printf 'map:\n  threads: 99\n' >"$out/range.yaml"
expect_refusal map_threads_range "map" --config "$out/range.yaml" --model "$out/good.vxw"
expect_refusal missing_config "cannot open the file" --config "$out/none.yaml"

rc=0
"$voxtrav" --config "$shipped" --model "$out/good.vxw" --check-config >"$out/ok.out" 2>&1 || rc=$?
if [[ $rc -ne 0 ]] || ! grep -q "^config ok: " "$out/ok.out" ||
   ! grep -q "sensor front: topic=/lidar/front/points frame_id=lidar_front" "$out/ok.out"; then
  echo "FAIL shipped config: exit $rc"; cat "$out/ok.out"; failures=1
else
  echo "ok   shipped config passes --check-config"
fi
[[ $failures -eq 0 ]] && echo PASS || { echo FAIL; exit 1; }
