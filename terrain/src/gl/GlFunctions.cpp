#include <terrain/gl/GlFunctions.h>

namespace terrain::gl {

Result<Functions> Functions::load(ProcLoader loader) {
  Functions f;
#define PARTERRA_GL_LOAD(type, name)                                                                                   \
  f.name = reinterpret_cast<type>(loader("gl" #name));                                                                 \
  if (f.name == nullptr) {                                                                                             \
    return fail("OpenGL entry point gl" #name " is missing (need an OpenGL 4.5 core context)");                        \
  }
  PARTERRA_GL_FUNCTIONS(PARTERRA_GL_LOAD)
#undef PARTERRA_GL_LOAD
  return f;
}

Result<GLuint> buildProgram(const Functions& gl, const char* vertexSource, const char* fragmentSource) {
  auto compile = [&](GLenum type, const char* source) -> Result<GLuint> {
    const GLuint s = gl.CreateShader(type);
    gl.ShaderSource(s, 1, &source, nullptr);
    gl.CompileShader(s);
    GLint ok = 0;
    gl.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (ok == 0) {
      char log[2048] = {};
      gl.GetShaderInfoLog(s, sizeof log, nullptr, log);
      gl.DeleteShader(s);
      return fail(std::string("OpenGL: shader does not compile: ") + log);
    }
    return s;
  };
  auto vs = compile(GL_VERTEX_SHADER, vertexSource);
  if (!vs) {
    return fail(vs.error());
  }
  auto fs = compile(GL_FRAGMENT_SHADER, fragmentSource);
  if (!fs) {
    gl.DeleteShader(*vs);
    return fail(fs.error());
  }
  const GLuint program = gl.CreateProgram();
  gl.AttachShader(program, *vs);
  gl.AttachShader(program, *fs);
  gl.LinkProgram(program);
  gl.DeleteShader(*vs);
  gl.DeleteShader(*fs);
  GLint linked = 0;
  gl.GetProgramiv(program, GL_LINK_STATUS, &linked);
  if (linked == 0) {
    char log[2048] = {};
    gl.GetProgramInfoLog(program, sizeof log, nullptr, log);
    gl.DeleteProgram(program);
    return fail(std::string("OpenGL: program does not link: ") + log);
  }
  return program;
}

} // namespace terrain::gl
