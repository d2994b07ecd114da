# Command-line tools: thin main()s over library calls. Each tool registers itself in a
# fragment tools/<name>.cmake so that parallel work on different tools does not conflict here.
file(GLOB tool_fragments CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
list(SORT tool_fragments)
foreach(fragment IN LISTS tool_fragments)
  include("${fragment}")
endforeach()
