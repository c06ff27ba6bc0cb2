# Two-process tests of the tools: voxtrav-lidar-sim publishes, voxtrav-echo subscribes, once over
# shared memory and once over UDP loopback (each on its own DDS domain so they can run in parallel).
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo)
  foreach(_case "shm;61" "udp;62")
    list(GET _case 0 _transport)
    list(GET _case 1 _domain)
    add_test(NAME runtime_tools_lidar_sim_to_echo_${_transport}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lidar_sim_echo_test.sh
                     $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav-echo> ${_transport}
                     ${_domain})
    set_tests_properties(runtime_tools_lidar_sim_to_echo_${_transport} PROPERTIES TIMEOUT 90
                         LABELS "dds;two_process")
  endforeach()
endif()

# The daemon needs no liboctomap (OctoMap interop is voxtrav::octomap_interop, interop/). Two
# checks, in one test: the libraries CMake links `voxtrav` with, transitively (the link line, which
# Debian's default --as-needed would hide from the binary), and the binary itself (NEEDED entries,
# ldd, octomap symbols), with the interop test binary as the control the ELF check must flag.
function(voxtrav_link_closure target out)
  set(_seen "")
  set(_queue ${target})
  while(_queue)
    list(POP_FRONT _queue _t)
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _t "${_t}")
    if(_t MATCHES "^\\$<" OR _t IN_LIST _seen)
      continue()
    endif()
    list(APPEND _seen ${_t})
    if(NOT TARGET ${_t})
      continue()
    endif()
    get_target_property(_real ${_t} ALIASED_TARGET)
    if(_real)
      list(APPEND _queue ${_real})
      continue()
    endif()
    get_target_property(_type ${_t} TYPE)
    get_target_property(_imported ${_t} IMPORTED)
    set(_props INTERFACE_LINK_LIBRARIES)
    if(NOT _imported AND NOT _type STREQUAL "INTERFACE_LIBRARY")
      list(APPEND _props LINK_LIBRARIES)
    endif()
    foreach(_p IN LISTS _props)
      get_target_property(_libs ${_t} ${_p})
      if(_libs)
        list(APPEND _queue ${_libs})
      endif()
    endforeach()
  endwhile()
  set(${out} "${_seen}" PARENT_SCOPE)
endfunction()

if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav)
  voxtrav_link_closure(voxtrav _daemon_links)
  string(REPLACE ";" "," _daemon_links "${_daemon_links}")
  add_test(NAME runtime_tools_daemon_without_octomap
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/no_octomap_test.sh $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:interop_octomap_test> "${_daemon_links}")
  set_tests_properties(runtime_tools_daemon_without_octomap PROPERTIES TIMEOUT 30
                       LABELS packaging)
endif()
