# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

# Injected by msgs/build.py as CMAKE_PROJECT_INCLUDE, so the interface packages themselves
# stay plain ament_cmake packages that build unchanged on a real ROS install.
#
# Why: the pip ROS message wheels export CMake targets (e.g.
# std_msgs::std_msgs__rosidl_generator_py) whose INTERFACE_INCLUDE_DIRECTORIES name the
# Python and NumPy include directories of the machine that built the wheels
# (.../include/python3.11, .../numpy/_core/include). CMake refuses to generate with a
# missing include path, so before generation every imported target's missing Python/NumPy
# include directory is pointed at this interpreter's (HPPF_PYTHON_INCLUDE_DIR,
# HPPF_NUMPY_INCLUDE_DIR, passed by build.py). The installed wheel files are not touched.

function(hppf_repair_pip_wheel_include_dirs)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT dirs)
      continue()
    endif()
    set(repaired "")
    set(changed FALSE)
    foreach(dir IN LISTS dirs)
      if(NOT IS_DIRECTORY "${dir}" AND dir MATCHES "/numpy/(_core|core)/include$")
        set(dir "${HPPF_NUMPY_INCLUDE_DIR}")
        set(changed TRUE)
      elseif(NOT IS_DIRECTORY "${dir}" AND dir MATCHES "/include/python3\\.[0-9]+$")
        set(dir "${HPPF_PYTHON_INCLUDE_DIR}")
        set(changed TRUE)
      endif()
      list(APPEND repaired "${dir}")
    endforeach()
    if(changed)
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${repaired}")
    endif()
  endforeach()
endfunction()

if(NOT HPPF_PYTHON_INCLUDE_DIR OR NOT HPPF_NUMPY_INCLUDE_DIR)
  message(FATAL_ERROR "pip_wheel_fixups.cmake needs HPPF_PYTHON_INCLUDE_DIR and HPPF_NUMPY_INCLUDE_DIR")
endif()
# Runs at the end of the top-level CMakeLists.txt, after every find_package().
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL hppf_repair_pip_wheel_include_dirs)
