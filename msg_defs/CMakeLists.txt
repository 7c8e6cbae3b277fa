cmake_minimum_required(VERSION 3.8)
project(dexr_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

# The PyPI wheels of ROS 2 Jazzy record include directories of the machine they were built on
# (e.g. /opt/python/cp311-cp311/include/python3.11). CMake refuses imported targets whose
# INTERFACE_INCLUDE_DIRECTORIES do not exist, so drop the missing ones. A normal apt/source
# install of Jazzy has no such paths and this loop changes nothing there.
function(dexr_drop_missing_include_dirs)
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_pkg IN ITEMS builtin_interfaces rosidl_runtime_c rosidl_typesupport_interface)
    foreach(_t IN LISTS ${_pkg}_TARGETS)
      list(APPEND _targets ${_t})
    endforeach()
  endforeach()
  foreach(_t IN LISTS _targets)
    if(TARGET ${_t})
      get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
      if(_dirs)
        set(_kept "")
        foreach(_d IN LISTS _dirs)
          if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
            list(APPEND _kept "${_d}")
          endif()
        endforeach()
        set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
      endif()
    endif()
  endforeach()
endfunction()
dexr_drop_missing_include_dirs()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Observation.msg"
  "msg/Action.msg"
  "msg/Transition.msg"
  "msg/PolicyWeights.msg"
  "msg/LearnerStatus.msg"
  "msg/EpisodeSummary.msg"
  "msg/EvaluationResult.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
