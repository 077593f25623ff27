# cmake -DMODE=... -P consumer.cmake: the steps of the install tests (tests/c/CMakeLists.txt).
#   MODE=install       cmake --install BUILD_DIR (CONFIG) into a fresh PREFIX
#   MODE=find_package  configure, build and run this folder's project against PREFIX in WORK
#   MODE=pkg_config    CC EXAMPLE $(pkg-config --cflags --libs mocaptensor) -lm, with
#                      PKG_CONFIG_PATH=PREFIX/LIBDIR/pkgconfig and an rpath to its libdir; run it
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}")
  endif()
endfunction()

set(cfg "")
set(build_type "")
if(CONFIG)
  set(cfg --config ${CONFIG})
  set(build_type -DCMAKE_BUILD_TYPE=${CONFIG})
endif()

if(MODE STREQUAL "install")
  unset(ENV{DESTDIR})
  file(REMOVE_RECURSE ${PREFIX})
  run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${PREFIX} ${cfg})
  foreach(f include/mocaptensor.h ${LIBDIR}/cmake/mocaptensor/mocaptensorConfig.cmake
            ${LIBDIR}/cmake/mocaptensor/mocaptensorConfigVersion.cmake
            ${LIBDIR}/pkgconfig/mocaptensor.pc ${LIBDIR}/libmocaptensor.a)
    if(NOT EXISTS ${PREFIX}/${f})
      message(FATAL_ERROR "cmake --install did not install ${f}")
    endif()
  endforeach()
elseif(MODE STREQUAL "find_package")
  file(REMOVE_RECURSE ${WORK})
  run(${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK} -G ${GENERATOR}
      -DCMAKE_C_COMPILER=${CC} ${build_type} -DCMAKE_PREFIX_PATH=${PREFIX}
      -DMCT_EXPECT_PREFIX=${PREFIX} -DMCT_EXAMPLE=${EXAMPLE})
  run(${CMAKE_COMMAND} --build ${WORK} ${cfg})
  foreach(exe readme_shared readme_static)
    file(GLOB_RECURSE path ${WORK}/${exe} ${WORK}/${exe}.exe)
    if(NOT path)
      message(FATAL_ERROR "no ${exe} built in ${WORK}")
    endif()
    list(GET path 0 path)
    run(${path})
  endforeach()
elseif(MODE STREQUAL "pkg_config")
  file(REMOVE_RECURSE ${WORK})
  file(MAKE_DIRECTORY ${WORK})
  set(ENV{PKG_CONFIG_PATH} ${PREFIX}/${LIBDIR}/pkgconfig)
  execute_process(COMMAND ${PKG_CONFIG} --cflags --libs mocaptensor OUTPUT_VARIABLE flags
                  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
  execute_process(COMMAND ${PKG_CONFIG} --variable=libdir mocaptensor OUTPUT_VARIABLE libdir
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0 OR NOT libdir)
    message(FATAL_ERROR "pkg-config does not find mocaptensor in $ENV{PKG_CONFIG_PATH}")
  endif()
  # the .pc file must point into the prefix under test
  get_filename_component(libdir ${libdir} REALPATH)
  get_filename_component(want ${PREFIX}/${LIBDIR} REALPATH)
  if(NOT libdir STREQUAL want)
    message(FATAL_ERROR "mocaptensor.pc gives libdir ${libdir}, not ${want}")
  endif()
  separate_arguments(flags UNIX_COMMAND "${flags}")
  string(REPLACE ";" " " shown "${flags}")
  message(STATUS "${CC} ${EXAMPLE} ${shown} -lm -Wl,-rpath,${libdir}")
  run(${CC} ${EXAMPLE} -o ${WORK}/readme_example ${flags} -lm -Wl,-rpath,${libdir})
  run(${WORK}/readme_example)
else()
  message(FATAL_ERROR "MODE must be install, find_package or pkg_config, not '${MODE}'")
endif()
