# cmake --install: the tools, the libraries with their public headers, a
# CMake package (find_package(parterra) gives parterra::terrain,
# parterra::loadbalance, parterra::parallel, parterra::app, ...), and man
# pages made from the tools' --help (help2man, when it is installed).
# cpack -G DEB packs the same as a Debian package with its dependencies.
include(CMakePackageConfigHelpers)

set(parterra_libraries
    terrain terrain_gl terrain_offscreen datatools loadbalance parallel parallel_model parallel_mpi
    parallel_render app_version app app_tile app_view)
set(parterra_tools parterra-tile parterra-render parterra-view parterra-predict)

install(TARGETS ${parterra_tools} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ${parterra_libraries} EXPORT parterraTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/parterra)
foreach(dir terrain loadbalance parallel data-tools app)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/parterra)
endforeach()

set(parterra_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/parterra)
install(EXPORT parterraTargets NAMESPACE parterra:: DESTINATION ${parterra_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/parterraConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/parterraConfig.cmake INSTALL_DESTINATION ${parterra_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/parterraConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/parterraConfig.cmake ${PROJECT_BINARY_DIR}/parterraConfigVersion.cmake
        DESTINATION ${parterra_cmake_dir})

# Man pages, generated at build time from --help and --version.
# (Off in the sanitizer builds: their tools are not the ones installed.)
option(PARTERRA_MAN_PAGES "Generate the tools' man pages with help2man" ON)
find_program(HELP2MAN help2man)
if(PARTERRA_MAN_PAGES AND HELP2MAN)
  set(pages)
  set(name_parterra-tile "tile DEM rasters into a quadtree LOD store, inspect, verify and export stores")
  set(name_parterra-render "render a camera path over a tile store offscreen, alone or under mpirun")
  set(name_parterra-view "fly over a tile store in a window, alone or under mpirun")
  set(name_parterra-predict "predict the frame times of 1 to 256 nodes from a one-rank trace")
  # parterra-tile's page holds every subcommand's --help too.
  set(subcommands_parterra-tile build info verify export export-mesh relief synth)
  foreach(tool ${parterra_tools})
    set(page ${PROJECT_BINARY_DIR}/man/${tool}.1)
    set(include_args)
    set(include_commands)
    if(subcommands_${tool})
      set(include_file ${PROJECT_BINARY_DIR}/man/${tool}.h2m)
      set(include_args --include=${include_file})
      set(include_commands COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:${tool}> -DOUTPUT=${include_file}
                           "-DSUBCOMMANDS=${subcommands_${tool}}" -P ${PROJECT_SOURCE_DIR}/cmake/SubcommandsSection.cmake)
    endif()
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      ${include_commands}
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --name=${name_${tool}} ${include_args} --output=${page}
              $<TARGET_FILE:${tool}>
      DEPENDS ${tool} ${PROJECT_SOURCE_DIR}/cmake/SubcommandsSection.cmake COMMENT "Man page of ${tool}" VERBATIM)
    list(APPEND pages ${page})
  endforeach()
  add_custom_target(parterra_man_pages ALL DEPENDS ${pages})
  install(FILES ${pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
elseif(PARTERRA_MAN_PAGES)
  message(STATUS "help2man not found: no man pages (apt-get install help2man)")
endif()

# cpack -G DEB (from the build folder): the package, its dependencies the
# Debian packages the tools and libraries need at run time and to build on.
set(CPACK_PACKAGE_NAME parterra)
set(CPACK_PACKAGE_VENDOR "parterra")
set(CPACK_PACKAGE_CONTACT "parterra developers <parterra@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Parallel, out-of-core terrain renderer and DEM tiler")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_STRIP_FILES ON) # no debug info in the package
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "libgdal32, libtinygltf2d, libglfw3, libosmesa6, libopenmpi3, openmpi-bin, libgeographiclib23, liblz4-1, libzstd1, zlib1g, \
libstdc++6, libc6, libgdal-dev, libglm-dev, libopenmpi-dev, libgeographiclib-dev, liblz4-dev, libzstd-dev, \
zlib1g-dev, libtinygltf-dev, libtomlplusplus-dev, libcli11-dev, nlohmann-json3-dev, libglfw3-dev, libosmesa6-dev, pkg-config")
include(CPack)
