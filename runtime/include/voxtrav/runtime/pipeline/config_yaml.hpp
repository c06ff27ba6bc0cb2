// The voxtrav daemon's YAML configuration (runtime/config/voxtrav.yaml) -> PipelineConfig.
//
// Format: every key optional (a missing key keeps the default of PipelineConfig::Defaults());
// unknown keys, wrong types, wrong list lengths and out-of-set names are errors naming the key
// and its line, e.g. "unknown key map.resolutoin_m (line 2) (known: ...)" or
// "map.threads (line 2): cannot read 'two' as an integer". yaml-cpp syntax errors become
// "YAML error at line N: <yaml-cpp's reason>".
//
// Bounds: the text must be at most kMaxConfigBytes (checked before yaml-cpp sees it, so a huge
// input cannot make yaml-cpp build millions of nodes); nesting is bounded by yaml-cpp's own depth
// guard (2000 levels; it throws, which is caught here) and `sensors` by kMaxSensors. Every exception
// yaml-cpp or the conversions throw (including std::bad_alloc) is caught and returned as a Status:
// these functions never throw.
//
// Allocation: set-up only (yaml-cpp builds a node tree; the config holds strings).
// Thread-safety: reentrant; no shared state.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"

namespace voxtrav::pipeline {

// Largest configuration text accepted (the shipped file is about 3 KiB).
inline constexpr std::size_t kMaxConfigBytes = std::size_t{64} << 10;

// Parses `yaml_text` into *out: *out is first reset to PipelineConfig::Defaults(), then every key
// present overrides its field. kInvalidArgument with the key, line and reason on any error (*out
// is then unspecified). Does not call PipelineConfig::Validate (callers apply command-line
// overrides first); an empty or comment-only text gives the defaults.
[[nodiscard]] Status ParseConfig(std::string_view yaml_text, PipelineConfig* out) noexcept;

// Reads the file at `path` (kNotFound "cannot open the file" if it cannot be read, kInvalidArgument
// if larger than kMaxConfigBytes), ParseConfig, then PipelineConfig::Validate. Every error is
// prefixed "config '<path>': ".
[[nodiscard]] Status LoadConfigFile(const std::string& path, PipelineConfig* out) noexcept;

}  // namespace voxtrav::pipeline
