# Install rules and the exported CMake package (find_package(hmtkit)), and a pkg-config file.
#
#   hmtkit::core     the steady-state and dynamic models (Eigen, Threads)
#   hmtkit::fitting  efficiency maps and Ceres fits of the loss models
#   hmtkit::design   design spaces, evaluators, NLopt/Ipopt searches, sampling
#   hmtkit::io       problem files (TOML), reports, CSV/JSON, gnuplot
#   hmtkit::hmtkit   all of them
# and the `hmt` command line. The libraries are static; the package finds the Debian
# packages they were built with (cmake/hmtkitConfig.cmake.in).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(HMT_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/hmtkit" CACHE STRING "Where the CMake package goes")

add_library(hmtkit INTERFACE)
target_link_libraries(hmtkit INTERFACE hmt_io hmt_design hmt_fitting hmt_core)
foreach(t core fitting design io)
  set_target_properties(hmt_${t} PROPERTIES EXPORT_NAME ${t} OUTPUT_NAME hmt_${t})
  add_library(hmtkit::${t} ALIAS hmt_${t})
endforeach()
add_library(hmtkit::hmtkit ALIAS hmtkit)

install(TARGETS hmt_core hmt_fitting hmt_design hmt_io hmtkit EXPORT hmtkitTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS hmt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The kernel modules, where the installed library looks for them (hmt/kernel.hpp).
foreach(isa IN LISTS HMT_KERNEL_ISAS)
  install(TARGETS hmt_kernel_${isa} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hmtkit)
endforeach()
install(DIRECTORY core/include/ fitting/include/ design/include/ io/include/ "${HMT_GENERATED_INCLUDE_DIR}/"
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
# The reference integrator (CVODE) is a test and benchmark tool: not installed.

install(EXPORT hmtkitTargets NAMESPACE hmtkit:: DESTINATION ${HMT_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/hmtkitConfig.cmake.in "${PROJECT_BINARY_DIR}/hmtkitConfig.cmake"
                              INSTALL_DESTINATION ${HMT_INSTALL_CMAKEDIR})
# 0.x: a minor release may change the interface, so only the same minor version is compatible.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/hmtkitConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/hmtkitConfig.cmake" "${PROJECT_BINARY_DIR}/hmtkitConfigVersion.cmake"
        DESTINATION ${HMT_INSTALL_CMAKEDIR})

if(HMT_NATIVE)
  set(HMT_PC_CFLAGS "-march=native")
else()
  set(HMT_PC_CFLAGS "")
endif()
# The prefix relative to the .pc file (LIBDIR/pkgconfig), so that the package can be moved.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(HMT_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  set(HMT_PC_PREFIX "\${pcfiledir}/..")
  string(REPLACE "/" ";" _hmt_libdir_parts "${CMAKE_INSTALL_LIBDIR}")
  foreach(_part IN LISTS _hmt_libdir_parts)
    string(APPEND HMT_PC_PREFIX "/..")
  endforeach()
endif()
configure_file(cmake/hmtkit.pc.in "${PROJECT_BINARY_DIR}/hmtkit.pc" @ONLY)
install(FILES "${PROJECT_BINARY_DIR}/hmtkit.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
