# `cmake --install` in an FHS layout (docs/deployment.md):
#   <prefix>/bin                    aclm, aclm-motor-emulator, aclm-sim-scene, aclm-lcm-spy
#   <prefix>/share/aclm/config      the configuration tree (robots, payloads, terrains, scenarios, can)
#   <prefix>/share/aclm/models      robot MJCF models
#   <prefix>/share/aclm/tools       plot scripts
#   <prefix>/share/aclm/lcm         the LCM type definitions (*.lcm)
#   <prefix>/share/java             aclm-lcmtypes.jar (when a JDK and liblcm-java are present)
#   <prefix>/lib/systemd/system     aclm.service, aclm-can.service
#   <prefix>/libexec/aclm           aclm-can-links (brings the CAN links up for the unit)
#   <sysconf>/aclm                  the site's files: aclm.env; configuration overriding the shipped tree
# <sysconf> is /etc for prefix /usr, else <prefix>/etc — the rule aclm/base/install_dirs.h
# applies at run time, so an installed binary finds its data wherever the prefix is.
include(GNUInstallDirs)

set(aclm_share_dir ${CMAKE_INSTALL_DATADIR}/aclm)

install(TARGETS aclm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(tool IN ITEMS aclm-motor-emulator aclm-sim-scene)
  if(TARGET ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

install(DIRECTORY ${PROJECT_SOURCE_DIR}/firmware/config/ DESTINATION ${aclm_share_dir}/config
        FILES_MATCHING PATTERN "*.toml")
install(FILES ${PROJECT_SOURCE_DIR}/sim_hal/models/b1_z1.xml DESTINATION ${aclm_share_dir}/models)
# Every plot script the binary runs (firmware/CMakeLists.txt's ACLM_TOOL_SCRIPTS: the run's,
# the experiments', the black box's), and the profile's (run by hand: aclm profile says how).
set(aclm_tool_files ${PROJECT_SOURCE_DIR}/docs/results/firmware_profile_plot.py)
foreach(script IN LISTS ACLM_TOOL_SCRIPTS)
  list(APPEND aclm_tool_files ${PROJECT_SOURCE_DIR}/docs/results/${script})
endforeach()
install(FILES ${aclm_tool_files} DESTINATION ${aclm_share_dir}/tools)
file(GLOB aclm_lcm_definitions CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/firmware/lcm/*.lcm)
install(FILES ${aclm_lcm_definitions} DESTINATION ${aclm_share_dir}/lcm)
if(TARGET aclm_lcm_java)
  install(FILES ${ACLM_LCM_JAR} DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
  install(PROGRAMS ${PROJECT_SOURCE_DIR}/toolchain/packaging/aclm-lcm-spy DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# The service units and the site's files depend on the prefix chosen at install time
# (`cmake --install --prefix`, CPack's /usr): AclmInstallSite.cmake configures them then.
install(CODE "set(ACLM_PACKAGING_DIR \"${PROJECT_SOURCE_DIR}/toolchain/packaging\")
set(ACLM_STAGING_DIR \"${PROJECT_BINARY_DIR}/packaging\")")
install(SCRIPT ${CMAKE_CURRENT_LIST_DIR}/AclmInstallSite.cmake)
