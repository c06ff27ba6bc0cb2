# The kernel registry's machinery. The registry itself, one line per family x variant, is the list
# VOXTRAV_KERNEL_REGISTRY in kernels/CMakeLists.txt; kernels/README.md ("Variants and the
# registry") explains it and how to add a variant.
#
# A registry line is a string of six fields separated by spaces; a field that is a list separates
# its items by commas, and "-" is the empty list:
#   family    the kernel family: its folder under src/, `Family::k<Family>` (snake_case -> CamelCase:
#             sparse_conv -> kSparseConv) and the ops table type `detail::<Family>Ops`
#   variant   lowercase ISA name: `Variant::k<Variant>` (first letter upper case: avx512vnni ->
#             kAvx512vnni), "<variant>" in logs and VOXTRAV_KERNELS, the namespace
#             voxtrav::kernels::detail::<variant>
#   arch      any | x86_64 | aarch64: the line is built only for that target processor
#   cpu       the CpuFeatures fields (cpu_features.hpp) the file's code needs
#   source    the implementation, relative to kernels/ (or absolute); it defines
#             `const <Family>Ops* detail::<variant>::<Family>() noexcept`
#   options   compile options of that one file (ISA flags; never global)
# Order matters: a variant's first line fixes its place in `Variant`, and automatic dispatch prefers
# a later variant to an earlier one. The first line must be scalar, and every family needs a scalar
# line needing no CPU feature (the fallback of every other variant).
#
# voxtrav_add_kernels(<target> <registry lines...>) adds to the library <target> the kernels'
# shared sources and every line built for this processor (with its options on that file only),
# and generates from the lines
#   <bin>/<target>_registry/public/voxtrav/kernels/registry.inc  (public: included by dispatch.hpp)
#     VOXTRAV_KERNEL_VARIANTS(X)  X(variant, kEnumerator) for every variant of every architecture
#     VOXTRAV_KERNEL_FAMILIES(X)  X(family, Family) for every family
#   <bin>/<target>_registry/private/kernel_implementations.inc   (for src/registry.hpp)
#     VOXTRAV_KERNEL_IMPLEMENTATIONS(X)           X(Family, variant, kEnumerator, cpu bits) per line built
#     VOXTRAV_KERNEL_IMPLEMENTATIONS_<Family>(X)  X(Family, variant, kEnumerator) per line built of one family
# in registry order. Sets the target properties VOXTRAV_KERNEL_REGISTRY (the lines, as given) and
# VOXTRAV_KERNEL_VARIANTS (the variants built, in registry order). Source file properties are
# directory-scoped in CMake, so call it from the directory that creates <target>.
set_property(GLOBAL PROPERTY VOXTRAV_KERNELS_DIR ${CMAKE_CURRENT_LIST_DIR})

# snake_case -> CamelCase (sparse_conv -> SparseConv, avx512_vnni -> Avx512Vnni).
function(_voxtrav_kernels_camel out text)
  string(REPLACE "_" ";" parts "${text}")
  set(result "")
  foreach(p ${parts})
    string(SUBSTRING "${p}" 0 1 first)
    string(SUBSTRING "${p}" 1 -1 rest)
    string(TOUPPER "${first}" first)
    string(APPEND result "${first}${rest}")
  endforeach()
  set(${out} "${result}" PARENT_SCOPE)
endfunction()

# Writes `content` to `path` only if it differs, so that a re-configure does not rebuild the kernels.
function(_voxtrav_kernels_write path content)
  file(WRITE "${path}.tmp" "${content}")
  configure_file("${path}.tmp" "${path}" COPYONLY)
endfunction()

function(voxtrav_add_kernels target)
  get_property(dir GLOBAL PROPERTY VOXTRAV_KERNELS_DIR)
  target_sources(${target} PRIVATE
    ${dir}/src/cpu_features.cpp
    ${dir}/src/dispatch.cpp
    ${dir}/src/worker_pool.cpp
    ${dir}/src/coords/coords.cpp
    ${dir}/src/rulebook/rulebook.cpp
    ${dir}/src/quant/quant.cpp
    ${dir}/src/sparse_conv/sparse_conv.cpp
    ${dir}/src/ray_walk/ray_walk.cpp
    ${dir}/src/activation/activation.cpp)
  target_link_libraries(${target} PUBLIC Threads::Threads)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    # _xgetbv needs XSAVE enabled for this one file; it runs only after CPUID reported OSXSAVE.
    set_source_files_properties(${dir}/src/cpu_features.cpp PROPERTIES COMPILE_OPTIONS -mxsave)
    set(this_arch x86_64)
  elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
    set(this_arch aarch64)
  else()
    set(this_arch none)
  endif()

  set(variants "")       # every variant named, in registry order
  set(families "")       # every family named, in registry order
  set(built_variants "")
  set(impls "")          # VOXTRAV_KERNEL_IMPLEMENTATIONS rows
  set(first TRUE)
  foreach(line ${ARGN})
    separate_arguments(f UNIX_COMMAND "${line}")
    list(LENGTH f n)
    if(NOT n EQUAL 6)
      message(FATAL_ERROR "kernel registry line needs 6 fields, not ${n}: '${line}'")
    endif()
    list(GET f 0 family)
    list(GET f 1 variant)
    list(GET f 2 arch)
    list(GET f 3 cpu)
    list(GET f 4 source)
    list(GET f 5 options)
    foreach(v cpu options)
      if("${${v}}" STREQUAL "-")
        set(${v} "")
      else()
        string(REPLACE "," ";" ${v} "${${v}}")
      endif()
    endforeach()
    if(first AND NOT variant STREQUAL "scalar")
      message(FATAL_ERROR "the first kernel registry line must be a scalar one: '${line}'")
    endif()
    set(first FALSE)
    if(variant STREQUAL "scalar" AND (cpu OR NOT arch STREQUAL "any"))
      message(FATAL_ERROR "a scalar line builds everywhere and needs no CPU feature: '${line}'")
    endif()
    if(NOT arch MATCHES "^(any|x86_64|aarch64)$")
      message(FATAL_ERROR "kernel registry arch must be any, x86_64 or aarch64: '${line}'")
    endif()
    if(NOT variant IN_LIST variants)
      list(APPEND variants ${variant})
    endif()
    if(NOT family IN_LIST families)
      list(APPEND families ${family})
    endif()
    list(APPEND _voxtrav_kernels_lines_${family} ${variant})
    if(arch STREQUAL "any" OR arch STREQUAL this_arch)
      get_filename_component(source "${source}" ABSOLUTE BASE_DIR ${dir})
      target_sources(${target} PRIVATE ${source})
      if(options)
        set_source_files_properties(${source} PROPERTIES COMPILE_OPTIONS "${options}")
      endif()
      _voxtrav_kernels_camel(Family ${family})
      _voxtrav_kernels_camel(Variant ${variant})
      set(bits "0u")
      foreach(c ${cpu})
        _voxtrav_kernels_camel(C ${c})
        string(APPEND bits " | kCpu${C}")
      endforeach()
      string(APPEND impls " \\\n  X(${Family}, ${variant}, k${Variant}, ${bits})")
      string(APPEND _voxtrav_kernels_impls_${Family} " \\\n  X(${Family}, ${variant}, k${Variant})")
      if(NOT variant IN_LIST built_variants)
        list(APPEND built_variants ${variant})
      endif()
    endif()
  endforeach()
  foreach(family ${families})
    if(NOT "scalar" IN_LIST _voxtrav_kernels_lines_${family})
      message(FATAL_ERROR "kernel family ${family} has no scalar line in the registry")
    endif()
  endforeach()

  string(CONCAT header "// Generated by voxtrav_add_kernels (kernels/registry.cmake) from the kernel "
                "registry in\n// kernels/CMakeLists.txt for ${target}; do not edit.\n#pragma once\n")
  string(CONCAT public "${header}\n// X(variant, kEnumerator): every variant of every architecture, in "
                "registry order.\n#define VOXTRAV_KERNEL_VARIANTS(X)")
  foreach(variant ${variants})
    _voxtrav_kernels_camel(Variant ${variant})
    string(APPEND public " \\\n  X(${variant}, k${Variant})")
  endforeach()
  string(APPEND public "\n\n// X(family, Family): every kernel family, in registry order.\n#define VOXTRAV_KERNEL_FAMILIES(X)")
  foreach(family ${families})
    _voxtrav_kernels_camel(Family ${family})
    string(APPEND public " \\\n  X(${family}, ${Family})")
  endforeach()
  string(CONCAT private "${header}\n// X(Family, variant, kEnumerator, cpu bits): every line built for "
                "this processor, in\n// registry order; cpu bits: the CpuFeatureBit mask of the line's "
                "CPU features.\n#define VOXTRAV_KERNEL_IMPLEMENTATIONS(X)${impls}\n")
  foreach(family ${families})
    _voxtrav_kernels_camel(Family ${family})
    string(APPEND private "\n// X(Family, variant, kEnumerator): the lines of ${family} built for this "
                          "processor.\n#define VOXTRAV_KERNEL_IMPLEMENTATIONS_${Family}(X)"
                          "${_voxtrav_kernels_impls_${Family}}\n")
  endforeach()
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/${target}_registry)
  _voxtrav_kernels_write(${gen}/public/voxtrav/kernels/registry.inc "${public}\n")
  _voxtrav_kernels_write(${gen}/private/kernel_implementations.inc "${private}")
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${dir}/include>
                                              $<BUILD_INTERFACE:${gen}/public>)
  target_include_directories(${target} PRIVATE ${gen}/private ${dir}/src)
  target_link_libraries(${target} PUBLIC voxtrav::common)
  set_target_properties(${target} PROPERTIES VOXTRAV_KERNEL_REGISTRY "${ARGN}"
                                             VOXTRAV_KERNEL_VARIANTS "${built_variants}")
endfunction()
