%YAML 1.2
---
model: !!str {path: "x\u00e9", keep_encoder_sets: yes}
map: {memory_budget_mb: .inf, threads: 0x10}
...
