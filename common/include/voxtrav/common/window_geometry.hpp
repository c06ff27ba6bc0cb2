// The network's input window in cells, the one definition every layer uses: the runtime's window
// extraction (runtime/map/window.hpp, with the sampling convention), the model file's default
// architecture (weights_format), the client's and tools' largest risk map, and the training crops
// (through the native module, sim_pipeline/bindings). 80 x 80 x 40 cells: 8 x 8 x 4 m at the
// default 0.1 m resolution, x forward, y left, z up. Header-only constants.
#pragma once

#include <cstddef>

namespace voxtrav {

inline constexpr int kWindowNx = 80;
inline constexpr int kWindowNy = 80;
inline constexpr int kWindowNz = 40;
inline constexpr std::size_t kWindowCells =
    static_cast<std::size_t>(kWindowNx) * kWindowNy * kWindowNz;

}  // namespace voxtrav
