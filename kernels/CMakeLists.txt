# kernels: sparse convolution, rulebooks, ray-walk and fp32 activation kernels; one family per
# folder under src/, one source file per ISA variant, all variants listed in one registry (below).
# See kernels/README.md (naming, the int8 scheme, the registry and how to add a variant).
include(${CMAKE_CURRENT_LIST_DIR}/registry.cmake)

# The kernel registry: one line per family x variant (fields: kernels/registry.cmake). It is
# expanded into the build (each line's file, with its options on that file only), the dispatch
# table of every family, the variant names and CPU checks, and the variant loops of the tests and
# benchmarks. Automatic dispatch prefers later variants.
set(VOXTRAV_KERNEL_REGISTRY
  # family    variant    arch    cpu                  source                              options
  "sparse_conv scalar     any     -                    src/sparse_conv/conv_scalar.cpp     -"
  "ray_walk    scalar     any     -                    src/ray_walk/walk_scalar.cpp        -"
  "activation  scalar     any     -                    src/activation/act_scalar.cpp       -"
  "sparse_conv avx2       x86_64  avx2,fma             src/sparse_conv/conv_avx2.cpp       -mavx2,-mfma"
  "ray_walk    avx2       x86_64  avx2                 src/ray_walk/walk_avx2.cpp          -mavx2"
  "activation  avx2       x86_64  avx2                 src/activation/act_avx2.cpp         -mavx2"
  "sparse_conv avx512vnni x86_64  avx2,fma,avx512_vnni src/sparse_conv/conv_avx512vnni.cpp -mavx512f,-mavx512bw,-mavx512vl,-mavx512vnni"
  "activation  avx512vnni x86_64  avx512_vnni          src/activation/act_avx512vnni.cpp   -mavx512f"
  "sparse_conv neon       aarch64 neon                 src/sparse_conv/conv_neon.cpp       -"
  "ray_walk    neon       aarch64 neon                 src/ray_walk/walk_neon.cpp          -"
  "activation  neon       aarch64 neon                 src/activation/act_neon.cpp         -"
  "sparse_conv neondot    aarch64 neon,neon_dotprod    src/sparse_conv/conv_neondot.cpp    -march=armv8.2-a+dotprod")

voxtrav_library(kernels)
voxtrav_add_kernels(voxtrav_kernels ${VOXTRAV_KERNEL_REGISTRY})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/voxtrav_kernels_registry/public/voxtrav/kernels/registry.inc
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/voxtrav/kernels)
