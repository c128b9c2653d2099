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

} // namespace terrain::gl
