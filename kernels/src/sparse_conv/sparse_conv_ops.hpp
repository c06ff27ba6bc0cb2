// Internal interface between the sparse convolution front end (sparse_conv.cpp: Plan, checks) and
// the per-ISA variants (one source file and one registry line each, compiled with that ISA's flags
// only; see src/registry.hpp for the shape every family shares).
//
// Rules for variant files, which keep ISA code from leaking into other translation units:
//  - everything lives in namespace voxtrav::kernels::detail::<variant>, helpers in an anonymous
//    namespace inside it; the file defines `const SparseConvOps* SparseConv() noexcept` there and
//    its conv functions write that namespace's `kSelf` to the job's `ran`;
//  - include only this header, <cstddef>/<cstdint>/<cstring> and the ISA intrinsics header; no
//    std:: templates or other inline functions that another unit could also instantiate (the
//    linker keeps one copy of an inline function, possibly the one compiled for the wider ISA);
//  - a variant may reuse another variant's functions through their pointers (neondot uses neon's
//    fp32 code), never by sharing inline code.
// This header itself declares only plain structs and functions.
#pragma once

#include <cstddef>
#include <cstdint>

#include "registry.hpp"

namespace voxtrav::kernels::detail {

// A rulebook, or the part of it that feeds one range of output rows, as raw arrays: the pairs of
// offset k to use are [begin[k], end[k]) (the whole rulebook: begin = offset_begin, end =
// offset_begin + 1).
struct RulebookView {
  const std::int32_t* begin;  // kvol entries
  const std::int32_t* end;    // kvol entries
  const std::int32_t* in;
  const std::int32_t* out;
  std::int32_t kvol;
};

// One int8 convolution Run over the output rows [row_begin, row_end) (the whole layer, or one chunk
// of it on one thread: SparseConvI8::Run with a pool). rb holds exactly those rows' pairs. The
// variant initializes, accumulates, requantizes and writes only those rows of acc and y (so jobs on
// disjoint row ranges may run concurrently, each with its own scratch). Row indices are absolute.
// All buffers were sized by Plan; the variant only reads and writes them.
struct ConvI8Job {
  const std::int8_t* x;        // n_in x cin input rows
  std::int32_t cin;
  RulebookView rb;
  const void* weights;         // packed by this variant's pack_i8
  std::int32_t cout;
  std::int32_t cout_pad;       // this variant's cout_pad(cout)
  const std::int32_t* bias;        // cout_pad entries (zero beyond cout)
  const std::int32_t* multiplier;  // cout_pad entries: QuantMultiplier::multiplier
  const std::int32_t* shift;       // cout_pad entries: QuantMultiplier::shift (-31 in padding)
  const std::int8_t* lut;      // 256 entries indexed by q + 128, or nullptr
  std::int32_t* acc;           // n_out x cout_pad scratch accumulators
  void* scratch;               // i8_scratch_bytes(cin) bytes, 64-byte aligned, this job's own
  std::int8_t* y;              // n_out x cout output rows
  std::int32_t row_begin, row_end;
  // kvol == 1 and pair p is (p, p) for every p < n_out (the 1x1 heads): output row o reads input
  // row o only, so a variant may stream the rows without the pair lists. Set by the front end.
  bool pointwise;
  Variant* ran;                // the variant's code writes its own id here
};

// One fp32 convolution Run over the output rows [row_begin, row_end): y = bias + sum W x (no
// activation; the front end applies it). Same row-range contract as ConvI8Job.
struct ConvF32Job {
  const float* x;
  std::int32_t cin;
  RulebookView rb;
  const void* weights;  // packed by pack_f32
  std::int32_t cout;
  std::int32_t cout_pad;
  const float* bias;    // cout_pad entries
  float* acc;           // n_out x cout_pad scratch
  void* scratch;        // f32_scratch_bytes(cin) bytes, 64-byte aligned, this job's own
  float* y;             // n_out x cout
  std::int32_t row_begin, row_end;
  Variant* ran;
};

struct SparseConvOps {
  std::int32_t (*cout_pad)(std::int32_t cout);
  // int8. Weights arrive as [kvol][cout][cin] int8 in [-127, 127].
  std::size_t (*i8_weight_bytes)(std::int32_t kvol, std::int32_t cin, std::int32_t cout);
  void (*pack_i8)(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst);
  std::size_t (*i8_scratch_bytes)(std::int32_t cin);
  void (*conv_i8)(const ConvI8Job& job);
  // fp32. Weights arrive as [kvol][cout][cin] float. f32_cout_pad may differ from cout_pad.
  std::int32_t (*f32_cout_pad)(std::int32_t cout);
  std::size_t (*f32_weight_bytes)(std::int32_t kvol, std::int32_t cin, std::int32_t cout);
  void (*pack_f32)(const float* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst);
  std::size_t (*f32_scratch_bytes)(std::int32_t cin);
  void (*conv_f32)(const ConvF32Job& job);
};

// Functions a variant shares with another one (through its table's pointers, never as inline code).
namespace avx2 {
// avx2's fp32 code, shared by avx512vnni. Reports Variant::kAvx2.
std::int32_t F32CoutPad(std::int32_t cout);
std::size_t F32WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout);
void PackF32(const float* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst);
std::size_t F32ScratchBytes(std::int32_t cin);
void ConvF32(const ConvF32Job& job);
}  // namespace avx2
namespace neon {
// neon's fp32 code, shared by neondot (dotprod adds nothing for fp32). Reports Variant::kNeon.
std::int32_t F32CoutPad(std::int32_t cout);
std::size_t F32WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout);
void PackF32(const float* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst);
std::size_t F32ScratchBytes(std::int32_t cin);
void ConvF32(const ConvF32Job& job);
}  // namespace neon

}  // namespace voxtrav::kernels::detail
