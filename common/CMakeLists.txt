# common: the status type and small utilities every voxtrav layer uses. Header-only.
voxtrav_library(common INTERFACE)
target_link_libraries(voxtrav_common INTERFACE fmt::fmt)
target_compile_features(voxtrav_common INTERFACE cxx_std_17)
