# kernels: sparse convolution kernels, one family per folder, one source file per ISA variant.
# For now: CPU feature detection, the basis of start-up dispatch.
voxtrav_library(kernels src/cpu_features.cpp)
target_link_libraries(voxtrav_kernels PUBLIC voxtrav::common)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # _xgetbv needs XSAVE enabled for this one file; it runs only after CPUID reported OSXSAVE.
  set_source_files_properties(src/cpu_features.cpp PROPERTIES COMPILE_OPTIONS -mxsave)
endif()
