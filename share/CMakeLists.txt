# Files installed beside the binary: the bash completion, and the man pages generated from the
# commands' --help by scripts/man-pages when help2man is installed (target `man`, built with all).
install(FILES bash-completion/granpipe DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
find_program(GP_HELP2MAN help2man)
if(GP_HELP2MAN)
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/man/granpipe.1
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/man-pages $<TARGET_FILE:granpipe> ${PROJECT_BINARY_DIR}/man
    DEPENDS granpipe ${PROJECT_SOURCE_DIR}/scripts/man-pages
    COMMENT "man pages from --help (help2man)" VERBATIM)
  add_custom_target(man ALL DEPENDS ${PROJECT_BINARY_DIR}/man/granpipe.1)
  install(DIRECTORY ${PROJECT_BINARY_DIR}/man/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1
          FILES_MATCHING PATTERN "granpipe*.1")
else()
  message(STATUS "help2man not found: no man pages (apt-get install help2man)")
endif()
