# cmake -P: a help2man include file (--include) holding the --help of every
# subcommand of TOOL, so parterra-tile's man page documents each one.
#   -DTOOL=path/to/parterra-tile -DOUTPUT=file.h2m -DSUBCOMMANDS="build;info;..."
set(text "[SUBCOMMANDS]\n")
foreach(sub ${SUBCOMMANDS})
  execute_process(COMMAND ${TOOL} ${sub} --help OUTPUT_VARIABLE help ERROR_VARIABLE help RESULT_VARIABLE status)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "${TOOL} ${sub} --help exited with ${status}: ${help}")
  endif()
  get_filename_component(name ${TOOL} NAME)
  string(REPLACE "${TOOL}" "${name}" help "${help}") # the usage line names the tool, not the build's path
  # roff: a backslash is written \e; a line starting with . or ' is escaped.
  string(REPLACE "\\" "\\e" help "${help}")
  string(REGEX REPLACE "\n([.'])" "\n\\\\&\\1" help "${help}")
  string(APPEND text ".SS ${sub}\n.nf\n${help}.fi\n")
endforeach()
file(WRITE ${OUTPUT} "${text}")
