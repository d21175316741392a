# Installs the GL-free library (anamorph::core … anamorph::project, anamorph::version and
# anamorph::anamorph, the lot) with
# its headers and a CMake package, so that another project can `find_package(anamorph)` and link
# `anamorph::anamorph`. The GL modules (render, view) and the studio's document model stay out: they
# belong to the apps, and their pkg-config'd GL targets would have to be re-created by every consumer.
# All of it is the install component "library" (`cmake --install BUILD --component library`); the apps
# install as the default component.
include(CMakePackageConfigHelpers)

set(ANAMORPH_EXPORTED_MODULES core model anim io rig field apply project)
set(ANAMORPH_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/anamorph)

set_target_properties(anamorph_all PROPERTIES EXPORT_NAME anamorph)
# anamorph::version (the generated anamorph/version.h) goes along, so a consumer can print the version.
set_target_properties(anamorph_version PROPERTIES EXPORT_NAME version)
target_include_directories(anamorph_version INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(FILES ${PROJECT_BINARY_DIR}/generated/anamorph/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/anamorph COMPONENT library)
set(exported_targets anamorph_all anamorph_version)
foreach(mod ${ANAMORPH_EXPORTED_MODULES})
  list(APPEND exported_targets anamorph_${mod})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/anamorph/${mod}
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/anamorph COMPONENT library)
endforeach()

install(TARGETS ${exported_targets} EXPORT anamorphTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT library
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT anamorphTargets NAMESPACE anamorph:: DESTINATION ${ANAMORPH_CMAKE_DIR} COMPONENT library)

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/anamorphConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/anamorphConfig.cmake
                              INSTALL_DESTINATION ${ANAMORPH_CMAKE_DIR})
# 0.x: a minor version may break the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/anamorphConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/anamorphConfig.cmake ${PROJECT_BINARY_DIR}/anamorphConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/FindOpenCVComponents.cmake
        DESTINATION ${ANAMORPH_CMAKE_DIR} COMPONENT library)
