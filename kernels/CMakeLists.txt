# kernels: sparse convolution and ray-walk kernels, one family per folder, one source file per ISA variant.
# See kernels/README.md (naming, the int8 scheme, how to add a variant).
voxtrav_library(kernels
  src/cpu_features.cpp
  src/dispatch.cpp
  src/coords/coords.cpp
  src/rulebook/rulebook.cpp
  src/quant/quant.cpp
  src/sparse_conv/sparse_conv.cpp
  src/sparse_conv/conv_scalar.cpp
  src/ray_walk/ray_walk.cpp
  src/ray_walk/walk_scalar.cpp)
target_link_libraries(voxtrav_kernels PUBLIC voxtrav::common)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # _xgetbv needs XSAVE enabled for this one file; it runs only after CPUID reported OSXSAVE.
  set_source_files_properties(src/cpu_features.cpp PROPERTIES COMPILE_OPTIONS -mxsave)
endif()

# voxtrav_kernel_variant(<name> <source> [compile options...]): adds one ISA variant. The options
# apply to that source file only (never globally), and VOXTRAV_KERNELS_HAVE_<NAME> tells the
# dispatcher (src/sparse_conv/sparse_conv.cpp, OpsFor) that the variant is built.
function(voxtrav_kernel_variant name source)
  target_sources(voxtrav_kernels PRIVATE ${source})
  if(ARGN)
    set_source_files_properties(${source} PROPERTIES COMPILE_OPTIONS "${ARGN}")
  endif()
  string(TOUPPER "${name}" upper)
  target_compile_definitions(voxtrav_kernels PRIVATE VOXTRAV_KERNELS_HAVE_${upper}=1)
endfunction()

if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  voxtrav_kernel_variant(avx2 src/sparse_conv/conv_avx2.cpp -mavx2 -mfma)
  voxtrav_kernel_variant(avx2 src/ray_walk/walk_avx2.cpp -mavx2)
  voxtrav_kernel_variant(avx512vnni src/sparse_conv/conv_avx512vnni.cpp
                         -mavx512f -mavx512bw -mavx512vl -mavx512vnni)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
  voxtrav_kernel_variant(neon src/sparse_conv/conv_neon.cpp)
  voxtrav_kernel_variant(neon src/ray_walk/walk_neon.cpp)
  voxtrav_kernel_variant(neondot src/sparse_conv/conv_neondot.cpp -march=armv8.2-a+dotprod)
endif()
