// libFuzzer target for pipeline::ParseConfig (the daemon's YAML configuration), then
// PipelineConfig::Validate on what it accepted. Arbitrary bytes are the file's text. Properties
// checked beyond "no crash, no exception escapes, no stack overflow, no out-of-bounds access"
// (AddressSanitizer + UBSan):
//   - a Status carries a reason exactly when it is not ok, and parse errors are kInvalidArgument;
//   - parsing is deterministic (the same text gives the same verdict and reason twice);
//   - a configuration that also passes Validate has 1..kMaxSensors sensors with unique names.
// Seeds: tests/runtime/pipeline/corpus/daemon_config (the shipped voxtrav.yaml and variants).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>
#include <string_view>

#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/config_yaml.hpp"

namespace {

using voxtrav::Status;
using voxtrav::pipeline::PipelineConfig;

void CheckStatus(const Status& s) {
  if (s.ok() != (s.message()[0] == '\0')) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  PipelineConfig config;
  const Status parsed = voxtrav::pipeline::ParseConfig(text, &config);
  CheckStatus(parsed);
  PipelineConfig again;
  const Status reparsed = voxtrav::pipeline::ParseConfig(text, &again);
  if (parsed.ok() != reparsed.ok() || std::strcmp(parsed.message(), reparsed.message()) != 0) {
    std::abort();
  }
  if (!parsed.ok()) {
    if (parsed.code() != voxtrav::StatusCode::kInvalidArgument) std::abort();
    return 0;
  }
  const Status valid = config.Validate();
  CheckStatus(valid);
  if (valid.ok()) {
    if (config.sensors.empty() || config.sensors.size() > voxtrav::pipeline::kMaxSensors) std::abort();
    std::set<std::string> names;
    for (const auto& s : config.sensors) {
      if (!names.insert(s.name).second) std::abort();
    }
  }
  return 0;
}
