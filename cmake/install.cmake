# Install rules of the C library (included by the top-level CMakeLists.txt when MCT_INSTALL is ON):
#   lib/libmocaptensor.so.0.1.0 (+ links), lib/libmocaptensor.a, include/mocaptensor.h,
#   lib/cmake/mocaptensor/ (find_package(mocaptensor CONFIG): mocaptensor::mocaptensor and
#   mocaptensor::mocaptensor_static), lib/pkgconfig/mocaptensor.pc.
include(CMakePackageConfigHelpers)
set(MCT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mocaptensor)

install(TARGETS mocaptensor EXPORT mocaptensorTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} NAMELINK_COMPONENT Development
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS mocaptensor_static EXPORT mocaptensorStaticTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/lib/mocaptensor.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Two export sets: the shared library's needs nothing else at the user's end, the static one's
# needs OpenCL, LAPACKE, OpenBLAS and Threads, which the config file looks for first.
install(EXPORT mocaptensorTargets NAMESPACE mocaptensor:: DESTINATION ${MCT_CMAKE_DIR})
install(EXPORT mocaptensorStaticTargets NAMESPACE mocaptensor:: DESTINATION ${MCT_CMAKE_DIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mocaptensorConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/mocaptensorConfig.cmake
                              INSTALL_DESTINATION ${MCT_CMAKE_DIR})
# SameMinorVersion: while the major version is 0 a minor release may change the API and ABI
# (fields added to the option structs), so 0.1.x accepts only 0.1.y >= x (as the soname 0.1).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mocaptensorConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mocaptensorConfig.cmake
              ${PROJECT_BINARY_DIR}/mocaptensorConfigVersion.cmake
        DESTINATION ${MCT_CMAKE_DIR})

# mocaptensor.pc finds its prefix from its own place (${pcfiledir}), so it stays right after
# `cmake --install --prefix DIR` or a move of the whole tree.
set(MCT_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(MCT_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH MCT_PC_UP /${MCT_PC_DIR} /)
  string(REGEX REPLACE "/$" "" MCT_PC_UP "${MCT_PC_UP}")
  set(MCT_PC_PREFIX "\${pcfiledir}/${MCT_PC_UP}")
endif()
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(MCT_PC_LIBDIR "${CMAKE_INSTALL_LIBDIR}")
else()
  set(MCT_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
endif()
if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(MCT_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
else()
  set(MCT_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/mocaptensor.pc.in ${PROJECT_BINARY_DIR}/mocaptensor.pc
               @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/mocaptensor.pc DESTINATION ${MCT_PC_DIR})
