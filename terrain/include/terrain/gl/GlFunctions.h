#pragma once
// The OpenGL 4.5 core entry points parterra uses, loaded through the
// context's own lookup (OSMesaGetProcAddress or glfwGetProcAddress): never
// link libGL beside libOSMesa (both export gl*, and with libGL first every
// call goes to glvnd and draws nothing).

#include <terrain/Result.h>

#include <GL/glcorearb.h>

namespace terrain::gl {

using ProcLoader = void* (*)(const char* name);

#define PARTERRA_GL_FUNCTIONS(X)                                                                                       \
  X(PFNGLGETSTRINGPROC, GetString)                                                                                     \
  X(PFNGLGETERRORPROC, GetError)                                                                                       \
  X(PFNGLVIEWPORTPROC, Viewport)                                                                                       \
  X(PFNGLSCISSORPROC, Scissor)                                                                                         \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                                                                   \
  X(PFNGLCLEARDEPTHPROC, ClearDepth)                                                                                   \
  X(PFNGLCLEARPROC, Clear)                                                                                             \
  X(PFNGLENABLEPROC, Enable)                                                                                           \
  X(PFNGLDISABLEPROC, Disable)                                                                                         \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                                                                     \
  X(PFNGLCLIPCONTROLPROC, ClipControl)                                                                                 \
  X(PFNGLFRONTFACEPROC, FrontFace)                                                                                     \
  X(PFNGLCULLFACEPROC, CullFace)                                                                                       \
  X(PFNGLPOLYGONMODEPROC, PolygonMode)                                                                                 \
  X(PFNGLFINISHPROC, Finish)                                                                                           \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                                                         \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                                                   \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                                                         \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                                                         \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                                                           \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                                                                       \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                                                                 \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                                                                       \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)                                                                 \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                                                                         \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                                                                   \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                                                                   \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                                                                 \
  X(PFNGLCREATESHADERPROC, CreateShader)                                                                               \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                                                               \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                                                             \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                                                                 \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                                                       \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                                                               \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                                                             \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                                                               \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                                                                 \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                                                               \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                                                     \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                                                             \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                                                                   \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                                                                   \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                                                       \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                                                                     \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                                                                     \
  X(PFNGLUNIFORM1IVPROC, Uniform1iv)                                                                                   \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                                                                                     \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                                                                                   \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                                                                     \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                                                         \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                                                                   \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                                                         \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                                                                   \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                                                             \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                                                                   \
  X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                                                                           \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                                                                                   \
  X(PFNGLBLENDFUNCPROC, BlendFunc)                                                                                     \
  X(PFNGLBUFFERDATAPROC, BufferData)                                                                                   \
  X(PFNGLBINDVERTEXBUFFERPROC, BindVertexBuffer)                                                                       \
  X(PFNGLVERTEXATTRIBFORMATPROC, VertexAttribFormat)                                                                   \
  X(PFNGLVERTEXATTRIBBINDINGPROC, VertexAttribBinding)                                                                 \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                                                         \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                                                               \
  X(PFNGLGENQUERIESPROC, GenQueries)                                                                                   \
  X(PFNGLDELETEQUERIESPROC, DeleteQueries)                                                                             \
  X(PFNGLBEGINQUERYPROC, BeginQuery)                                                                                   \
  X(PFNGLENDQUERYPROC, EndQuery)                                                                                       \
  X(PFNGLGETQUERYOBJECTUI64VPROC, GetQueryObjectui64v)                                                                 \
  X(PFNGLGENTEXTURESPROC, GenTextures)                                                                                 \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                                                           \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                                                                                 \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                                                             \
  X(PFNGLTEXSTORAGE2DPROC, TexStorage2D)                                                                               \
  X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                                                                             \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                                                             \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                                                               \
  X(PFNGLUNIFORM3IPROC, Uniform3i)                                                                                     \
  X(PFNGLUNIFORM4IPROC, Uniform4i)

// One context's entry points (null until load()).
struct Functions {
#define PARTERRA_GL_MEMBER(type, name) type name = nullptr;
  PARTERRA_GL_FUNCTIONS(PARTERRA_GL_MEMBER)
#undef PARTERRA_GL_MEMBER

  // Loads every entry point; fails naming the first one missing.
  static Result<Functions> load(ProcLoader loader);
};

// Compiles and links a vertex and a fragment shader into a program; a failure
// carries the driver's log.
Result<GLuint> buildProgram(const Functions& gl, const char* vertexSource, const char* fragmentSource);

} // namespace terrain::gl
