# Turns shaders/*.glsl into one C++ source of raw strings (run with cmake -P at build time).
# Inputs: OUTPUT (the .cpp to write), SOURCES (;-separated absolute paths of the .glsl files).
# Each file becomes one entry of kShaderFiles, in the order given; its index + 1 is the GLSL
# source-string number the program assembler puts in its `#line 1 N` directive.
set(content "// Generated from shaders/*.glsl by gpu/embed_shaders.cmake: do not edit.\n")
string(APPEND content "#include \"shader_sources.h\"\n\nnamespace vs::gpu {\n\n")
string(APPEND content "const std::vector<ShaderFile>& embeddedShaderFiles() {\n")
string(APPEND content "  static const std::vector<ShaderFile> files = {\n")
foreach(src IN LISTS SOURCES)
  get_filename_component(name "${src}" NAME)
  file(READ "${src}" text)
  string(FIND "${text}" ")vs_glsl\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${src}: contains the raw-string delimiter )vs_glsl\"")
  endif()
  string(APPEND content "      {\"${name}\", R\"vs_glsl(${text})vs_glsl\"},\n")
endforeach()
string(APPEND content "  };\n  return files;\n}\n\n}  // namespace vs::gpu\n")
# Rewrite only on change, so an unchanged shader set does not recompile the file.
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
  if(old STREQUAL content)
    return()
  endif()
endif()
file(WRITE "${OUTPUT}" "${content}")
