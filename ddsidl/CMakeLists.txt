# ddsidl: ROS 2 message types as IDL, turned into Fast DDS C++ types at build time.
#
# Each IDL is generated separately by Debian's fastddsgen (`-typeros2 -cs`, no `-typeobject`), into
# a private scratch folder (fastddsgen also re-emits every included IDL there), with a private
# temporary folder for its preprocessor output (the default, /tmp, is shared: two fastddsgen runs
# on the same IDL, e.g. from two build trees, can clobber each other's); only the IDL's own
# four files are copied to ${VOXTRAV_IDL_GEN_DIR}/<pkg>/msg/, so each type is compiled exactly once.
# The generated types register under ROS 2's names (e.g. sensor_msgs::msg::dds_::PointCloud2_), and
# their C++ classes live in ROS-style namespaces (sensor_msgs::msg::PointCloud2).
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(VOXTRAV_IDL_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/idl)
set(VOXTRAV_IDL_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(VOXTRAV_IDL_TYPES
  builtin_interfaces/msg/Time
  std_msgs/msg/Header
  sensor_msgs/msg/PointField
  sensor_msgs/msg/PointCloud2
  sensor_msgs/msg/JointState
  geometry_msgs/msg/Vector3
  geometry_msgs/msg/Point
  geometry_msgs/msg/Quaternion
  geometry_msgs/msg/Pose
  geometry_msgs/msg/PoseStamped
  geometry_msgs/msg/PoseWithCovariance
  geometry_msgs/msg/Twist
  geometry_msgs/msg/TwistWithCovariance
  geometry_msgs/msg/Transform
  geometry_msgs/msg/TransformStamped
  nav_msgs/msg/Odometry
  nav_msgs/msg/Path
  tf2_msgs/msg/TFMessage
  diagnostic_msgs/msg/KeyValue
  diagnostic_msgs/msg/DiagnosticStatus
  diagnostic_msgs/msg/DiagnosticArray
  voxtrav_msgs/msg/RiskMap
  std_srvs/srv/Trigger
)

file(GLOB_RECURSE _all_idl CONFIGURE_DEPENDS ${VOXTRAV_IDL_ROOT}/*.idl)
set(_gen_sources)
set(_gen_headers)
foreach(type ${VOXTRAV_IDL_TYPES})
  get_filename_component(_name ${type} NAME)
  get_filename_component(_dir ${type} DIRECTORY)
  string(REPLACE "/" "_" _scratch ${type})
  set(_scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch/${_scratch})
  set(_out ${VOXTRAV_IDL_GEN_DIR}/${_dir})
  set(_files ${_name}.h ${_name}.cxx ${_name}PubSubTypes.h ${_name}PubSubTypes.cxx)
  set(_outputs)
  set(_copies)
  foreach(f ${_files})
    list(APPEND _outputs ${_out}/${f})
    list(APPEND _copies COMMAND ${CMAKE_COMMAND} -E copy_if_different ${_scratch}/${f} ${_out}/${f})
  endforeach()
  add_custom_command(
    OUTPUT ${_outputs}
    COMMAND ${CMAKE_COMMAND} -E remove_directory ${_scratch}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_scratch} ${_scratch}.tmp ${_out}
    COMMAND ${FASTDDSGEN} -typeros2 -cs -replace -d ${_scratch} -t ${_scratch}.tmp
            -I ${VOXTRAV_IDL_ROOT} ${VOXTRAV_IDL_ROOT}/${type}.idl > ${_scratch}.log
    ${_copies}
    DEPENDS ${_all_idl}
    COMMENT "fastddsgen ${type}.idl"
    VERBATIM)
  list(APPEND _gen_sources ${_out}/${_name}.cxx ${_out}/${_name}PubSubTypes.cxx)
  list(APPEND _gen_headers ${_out}/${_name}.h ${_out}/${_name}PubSubTypes.h)
  install(FILES ${_out}/${_name}.h ${_out}/${_name}PubSubTypes.h
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/voxtrav/ddsidl/${_dir})
endforeach()

add_library(voxtrav_ddsidl ${_gen_sources} ${_gen_headers})
add_library(voxtrav::ddsidl ALIAS voxtrav_ddsidl)
set_target_properties(voxtrav_ddsidl PROPERTIES EXPORT_NAME ddsidl)
target_include_directories(voxtrav_ddsidl PUBLIC
  $<BUILD_INTERFACE:${VOXTRAV_IDL_GEN_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/voxtrav/ddsidl>)
target_link_libraries(voxtrav_ddsidl PUBLIC fastrtps fastcdr)
# Generated code: built with the project's sanitizer flags but not with -Werror.
target_compile_options(voxtrav_ddsidl PRIVATE -w)
set_property(GLOBAL APPEND PROPERTY VOXTRAV_EXPORTED_TARGETS voxtrav_ddsidl)
install(DIRECTORY ${VOXTRAV_IDL_ROOT}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/voxtrav/idl)
# The same voxtrav_msgs types as ROS 2 interface package sources (package.xml, CMakeLists.txt with
# rosidl_generate_interfaces, msg/*.msg), for ROS 2 users to build with colcon (docs/ros2.md).
install(DIRECTORY ros2/voxtrav_msgs DESTINATION ${CMAKE_INSTALL_DATADIR}/voxtrav/ros2)
