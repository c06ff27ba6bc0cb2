#include "voxtrav/interop/octomap_format.hpp"

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <system_error>

namespace voxtrav::interop {

namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Splits the first whitespace-delimited token off `s` (trimmed); `s` keeps the rest.
std::string_view TakeToken(std::string_view* s) {
  *s = Trim(*s);
  std::size_t n = 0;
  while (n < s->size() && !IsSpace((*s)[n])) ++n;
  const std::string_view token = s->substr(0, n);
  s->remove_prefix(n);
  return token;
}

// Shown in reasons: at most 32 bytes of a header value.
std::string_view Shown(std::string_view s) { return s.substr(0, 32); }

// The whole of `text` as a double: std::errc() on success, result_out_of_range when it overflows,
// invalid_argument otherwise (nothing or something else after the number).
// std::from_chars for double where the library has it (GCC 11+); GCC 10's libstdc++ (the JetPack
// build, cmake/aarch64-jetpack.cmake) has only the integer overloads, so there the text must be
// a plain decimal ([-]digits[.digits][(e|E)[+|-]digits], what OctoMap writes), converted by
// strtod (the process keeps the "C" locale: nothing calls setlocale), or, as from_chars takes
// them, [-]inf, [-]infinity or [-]nan in any case (the callers' range checks refuse them with
// the same reason on both paths).
std::errc ParseWholeDouble(std::string_view text, double* out) {
#if defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
  const auto r = std::from_chars(text.data(), text.data() + text.size(), *out);
  if (r.ec != std::errc()) return r.ec;
  return r.ptr == text.data() + text.size() ? std::errc() : std::errc::invalid_argument;
#else
  std::size_t i = 0;
  const bool negative = !text.empty() && text[0] == '-';
  std::string word(text.substr(negative ? 1 : 0));
  for (char& c : word) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (word == "inf" || word == "infinity") {
    *out = negative ? -HUGE_VAL : HUGE_VAL;
    return std::errc();
  }
  if (word == "nan") {
    *out = negative ? -std::nan("") : std::nan("");
    return std::errc();
  }
  const auto digits = [&] {
    const std::size_t from = i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i;
    return i - from;
  };
  if (i < text.size() && text[i] == '-') ++i;
  std::size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return std::errc::invalid_argument;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (digits() == 0) return std::errc::invalid_argument;
  }
  if (i != text.size()) return std::errc::invalid_argument;
  const std::string copy(text);  // strtod needs the terminating NUL
  errno = 0;
  *out = std::strtod(copy.c_str(), nullptr);
  return errno == ERANGE ? std::errc::result_out_of_range : std::errc();
#endif
}

// A node whose record is still to be read: its lowest key corner and depth.
struct Pending {
  std::uint16_t key[3];
  std::uint8_t depth;
};

// Depth first, each popped node pushes at most 8 children: at most 7 wait per level (below 16).
constexpr std::size_t kStackCapacity = 8 * kOcTreeDepth + 1;

Pending ChildOf(const Pending& p, int i) {
  const auto span = static_cast<std::uint16_t>(1u << (kOcTreeDepth - 1 - p.depth));
  Pending c = p;
  c.depth = static_cast<std::uint8_t>(p.depth + 1);
  for (int a = 0; a < 3; ++a) {
    if ((i >> a) & 1) c.key[a] = static_cast<std::uint16_t>(c.key[a] + span);
  }
  return c;
}

OctomapLeaf LeafOf(const Pending& p, bool occupied, float log_odds) {
  OctomapLeaf l;
  l.key[0] = p.key[0];
  l.key[1] = p.key[1];
  l.key[2] = p.key[2];
  l.depth = p.depth;
  l.occupied = occupied;
  l.log_odds = log_odds;
  return l;
}

Status TooManyNodes(std::uint64_t size, std::size_t offset) {
  return Status::Error(StatusCode::kCorrupt,
                       "tree holds more than the {} nodes its header promises (at byte {})", size,
                       offset);
}

Status WalkBinary(std::string_view bytes, const OctomapHeader& h, OctomapTreeSummary* s,
                  OctomapLeafFn on_leaf, void* ctx) {
  Pending stack[kStackCapacity];
  std::size_t top = 0;
  stack[top++] = Pending{{0, 0, 0}, 0};
  std::size_t pos = h.data_offset;
  s->nodes = 1;
  while (top > 0) {
    const Pending p = stack[--top];
    if (bytes.size() - pos < 2) {
      return Status::Error(StatusCode::kCorrupt,
                           "tree data truncated at byte {}: the record of a depth-{} node needs 2 "
                           "bytes, {} left",
                           pos, p.depth, bytes.size() - pos);
    }
    const std::size_t record = pos;
    const unsigned masks[2] = {static_cast<unsigned char>(bytes[pos]),
                               static_cast<unsigned char>(bytes[pos + 1])};
    pos += 2;
    Pending inner[8];
    int n_inner = 0, n_children = 0;
    for (int i = 0; i < 8; ++i) {
      const unsigned bits = (masks[i / 4] >> (2 * (i % 4))) & 3u;
      if (bits == 0) continue;
      ++n_children;
      const Pending c = ChildOf(p, i);
      if (bits == 3) {
        if (c.depth >= kOcTreeDepth) {
          return Status::Error(StatusCode::kCorrupt,
                               "node record at byte {} (depth {}) makes child {} an inner node "
                               "below the last level ({})",
                               record, p.depth, i, kOcTreeDepth);
        }
        inner[n_inner++] = c;
        continue;
      }
      const bool occupied = bits == 2;  // bit 2j+1 alone
      ++s->leaves;
      s->occupied_leaves += occupied ? 1 : 0;
      if (on_leaf) on_leaf(ctx, LeafOf(c, occupied, 0.0f));
    }
    if (n_children == 0) {
      if (p.depth != 0) {
        return Status::Error(StatusCode::kCorrupt,
                             "inner node record at byte {} (depth {}) has no children", record,
                             p.depth);
      }
      // liboctomap: a root without children keeps its initial occupied log-odds.
      ++s->leaves;
      ++s->occupied_leaves;
      if (on_leaf) on_leaf(ctx, LeafOf(p, true, 0.0f));
    }
    s->nodes += static_cast<std::uint64_t>(n_children);
    if (h.has_size && s->nodes > h.size) return TooManyNodes(h.size, record);
    for (int k = n_inner - 1; k >= 0; --k) {
      if (top == kStackCapacity) {
        return Status::Error(StatusCode::kInternal, "tree walk stack overflow at byte {}", record);
      }
      stack[top++] = inner[k];
    }
  }
  s->end_offset = pos;
  return Status::Ok();
}

Status WalkFull(std::string_view bytes, const OctomapHeader& h, OctomapTreeSummary* s,
                OctomapLeafFn on_leaf, void* ctx) {
  constexpr std::size_t kRecord = sizeof(float) + 1;
  Pending stack[kStackCapacity];
  std::size_t top = 0;
  stack[top++] = Pending{{0, 0, 0}, 0};
  std::size_t pos = h.data_offset;
  while (top > 0) {
    const Pending p = stack[--top];
    if (bytes.size() - pos < kRecord) {
      return Status::Error(StatusCode::kCorrupt,
                           "tree data truncated at byte {}: the record of a depth-{} node needs {} "
                           "bytes, {} left",
                           pos, p.depth, kRecord, bytes.size() - pos);
    }
    const std::size_t record = pos;
    float value;
    std::memcpy(&value, bytes.data() + pos, sizeof(float));
    const auto children = static_cast<unsigned char>(bytes[pos + sizeof(float)]);
    pos += kRecord;
    ++s->nodes;
    if (h.has_size && s->nodes > h.size) return TooManyNodes(h.size, record);
    if (!std::isfinite(value)) {
      return Status::Error(StatusCode::kCorrupt, "node record at byte {} has a non-finite log-odds",
                           record);
    }
    if (children == 0) {
      ++s->leaves;
      const bool occupied = value >= 0.0f;
      s->occupied_leaves += occupied ? 1 : 0;
      if (on_leaf) on_leaf(ctx, LeafOf(p, occupied, value));
      continue;
    }
    if (p.depth >= kOcTreeDepth) {
      return Status::Error(StatusCode::kCorrupt,
                           "node record at byte {} has children below the last level ({})", record,
                           kOcTreeDepth);
    }
    for (int i = 7; i >= 0; --i) {
      if (((children >> i) & 1u) == 0) continue;
      if (top == kStackCapacity) {
        return Status::Error(StatusCode::kInternal, "tree walk stack overflow at byte {}", record);
      }
      stack[top++] = ChildOf(p, i);
    }
  }
  s->end_offset = pos;
  return Status::Ok();
}

}  // namespace

Status ParseOctomapHeader(std::string_view bytes, const OctomapLimits& limits,
                          OctomapHeader* header) noexcept {
  OctomapHeader h;
  const std::size_t limit = bytes.size() < limits.max_header_bytes ? bytes.size()
                                                                   : limits.max_header_bytes;
  std::size_t eol = bytes.substr(0, limit).find('\n');
  h.first_line = bytes.substr(0, eol == std::string_view::npos ? limit : eol);
  if (h.first_line.substr(0, kOctomapBinaryHeader.size()) == kOctomapBinaryHeader) {
    h.encoding = OctomapEncoding::kBinary;
  } else if (h.first_line.substr(0, kOctomapFullHeader.size()) == kOctomapFullHeader) {
    h.encoding = OctomapEncoding::kFull;
  } else {
    return Status::Error(StatusCode::kCorrupt,
                         "not an OctoMap OcTree file (the first line must start with '{}' or '{}')",
                         kOctomapBinaryHeader, kOctomapFullHeader);
  }
  std::string_view size_text, res_text;
  bool have_res = false, have_data = false;
  std::size_t pos = eol == std::string_view::npos ? limit : eol + 1;
  while (pos < limit) {
    eol = bytes.substr(0, limit).find('\n', pos);
    if (eol == std::string_view::npos) break;
    std::string_view rest = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    const std::string_view keyword = TakeToken(&rest);
    if (keyword.empty() || keyword[0] == '#') continue;
    if (keyword == "data") {
      have_data = true;
      break;
    }
    if (keyword == "id") {
      h.id = TakeToken(&rest);
    } else if (keyword == "size") {
      size_text = TakeToken(&rest);
      h.has_size = true;
    } else if (keyword == "res") {
      res_text = TakeToken(&rest);
      have_res = true;
    }
  }
  if (!have_data) {
    return Status::Error(StatusCode::kCorrupt, "no 'data' line in the first {} bytes of the header",
                         limit);
  }
  h.data_offset = pos;
  if (h.id.empty()) return Status::Error(StatusCode::kCorrupt, "header without an id");
  if (h.id != "OcTree") {
    return Status::Error(StatusCode::kUnsupported, "tree type '{}' (only OcTree is supported)",
                         Shown(h.id));
  }
  if (!have_res) return Status::Error(StatusCode::kCorrupt, "header without a res line");
  {
    double res = 0.0;
    const std::errc ec = ParseWholeDouble(res_text, &res);
    if (ec == std::errc::result_out_of_range) {
      return Status::Error(StatusCode::kCorrupt, "res '{}' is outside [{}, {}] m", Shown(res_text),
                           limits.min_resolution_m, limits.max_resolution_m);
    }
    if (ec != std::errc()) {
      return Status::Error(StatusCode::kCorrupt, "res '{}' is not a number", Shown(res_text));
    }
    if (!std::isfinite(res) || !(res >= limits.min_resolution_m) ||
        !(res <= limits.max_resolution_m)) {
      return Status::Error(StatusCode::kCorrupt, "res {} m is outside [{}, {}] m", res,
                           limits.min_resolution_m, limits.max_resolution_m);
    }
    h.resolution_m = res;
  }
  if (!h.has_size) {
    if (limits.require_size) {
      return Status::Error(StatusCode::kCorrupt, "header without a size line (the node count)");
    }
  } else {
    const auto r =
        std::from_chars(size_text.data(), size_text.data() + size_text.size(), h.size, 10);
    if (r.ec == std::errc::result_out_of_range) {
      return Status::Error(StatusCode::kBudgetExceeded,
                           "size {} nodes is above the configured maximum of {}", Shown(size_text),
                           limits.max_nodes);
    }
    if (r.ec != std::errc() || r.ptr != size_text.data() + size_text.size()) {
      return Status::Error(StatusCode::kCorrupt, "size '{}' is not a node count",
                           Shown(size_text));
    }
    if (h.size > limits.max_nodes) {
      return Status::Error(StatusCode::kBudgetExceeded,
                           "size {} nodes is above the configured maximum of {}", h.size,
                           limits.max_nodes);
    }
    const std::uint64_t data = bytes.size() - h.data_offset;
    const std::uint64_t capacity = h.encoding == OctomapEncoding::kBinary
                                       ? (data >= 2 ? 1 + 8 * (data / 2) : 0)
                                       : data / (sizeof(float) + 1);
    if (h.size > capacity) {
      return Status::Error(StatusCode::kCorrupt,
                           "size {} nodes cannot fit in the {} bytes after the header (at most {})",
                           h.size, data, capacity);
    }
  }
  *header = h;
  return Status::Ok();
}

Status WalkOctomapTree(std::string_view bytes, const OctomapHeader& header,
                       OctomapTreeSummary* summary, OctomapLeafFn on_leaf, void* context) noexcept {
  OctomapTreeSummary s;
  s.end_offset = header.data_offset;
  if (header.data_offset > bytes.size()) {
    return Status::Error(StatusCode::kInvalidArgument, "tree data offset {} beyond {} bytes",
                         header.data_offset, bytes.size());
  }
  if (!(header.has_size && header.size == 0)) {
    VOXTRAV_RETURN_IF_ERROR(header.encoding == OctomapEncoding::kBinary
                                ? WalkBinary(bytes, header, &s, on_leaf, context)
                                : WalkFull(bytes, header, &s, on_leaf, context));
    if (header.has_size && s.nodes != header.size) {
      return Status::Error(StatusCode::kCorrupt,
                           "tree holds {} nodes (bytes {} to {}), its header promises {}", s.nodes,
                           header.data_offset, s.end_offset, header.size);
    }
  }
  if (summary) *summary = s;
  return Status::Ok();
}

Status ValidateOctomap(std::string_view bytes, const OctomapLimits& limits, OctomapHeader* header,
                       OctomapTreeSummary* summary) noexcept {
  OctomapHeader h;
  VOXTRAV_RETURN_IF_ERROR(ParseOctomapHeader(bytes, limits, &h));
  VOXTRAV_RETURN_IF_ERROR(WalkOctomapTree(bytes, h, summary));
  if (header) *header = h;
  return Status::Ok();
}

}  // namespace voxtrav::interop
