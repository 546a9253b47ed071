# Every dependency comes from a Debian package (scripts/install-deps.sh installs them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(NLopt REQUIRED CONFIG)            # libnlopt-dev: NLopt::nlopt
find_package(Ceres REQUIRED CONFIG)            # libceres-dev: Ceres::ceres
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)   # coinor-libipopt-dev 3.11
find_package(tomlplusplus REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(fmt REQUIRED CONFIG)
# libsundials-dev: CVODE, the reference integrator of the dynamic model (tests, benchmark).
# Found by its libraries: SUNDIALS' own CMake package pulls in MPI, hypre and PETSc.
find_path(SUNDIALS_INCLUDE_DIR cvode/cvode.h REQUIRED)
foreach(lib cvode nvecserial sunmatrixdense sunlinsoldense)
  find_library(SUNDIALS_${lib}_LIBRARY sundials_${lib} REQUIRED)
  list(APPEND SUNDIALS_LIBRARIES ${SUNDIALS_${lib}_LIBRARY})
endforeach()
add_library(hmt_sundials INTERFACE)
target_include_directories(hmt_sundials SYSTEM INTERFACE ${SUNDIALS_INCLUDE_DIR})
target_link_libraries(hmt_sundials INTERFACE ${SUNDIALS_LIBRARIES})

# OpenMPI (libopenmpi-dev) for `mpirun -n N hmt sweep`; without it hmt runs as one process.
find_package(MPI COMPONENTS CXX QUIET)
option(HMT_MPI "Build hmt with MPI (design sweeps over ranks)" ${MPI_CXX_FOUND})
if(HMT_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "HMT_MPI is ON but no MPI was found: install libopenmpi-dev (scripts/install-deps.sh)")
endif()
