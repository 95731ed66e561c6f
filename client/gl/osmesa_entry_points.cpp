// The GL 4.5 direct-state-access entry points libOSMesa does not export (it exports up to 4.3 and
// hands out the rest through OSMesaGetProcAddress): defined here with the prototypes of
// <GL/glcorearb.h>, each forwarding to the pointer OSMesa gives, looked up on first use. Only the
// OSMesa build links this (client/gl/osmesa_context.h); the list is what the gl45 path and its tests call.
#include "client/gl/gl.h"

#include <GL/osmesa.h>

#define LW_OSMESA_ENTRY(ret, name, params, args)                                                  \
    extern "C" ret APIENTRY name params {                                                        \
        static const auto fn = reinterpret_cast<decltype(&::name)>(OSMesaGetProcAddress(#name)); \
        return fn args;                                                                           \
    }

LW_OSMESA_ENTRY(void, glBindTextureUnit, (GLuint unit, GLuint texture), (unit, texture))
LW_OSMESA_ENTRY(GLenum, glCheckNamedFramebufferStatus, (GLuint framebuffer, GLenum target), (framebuffer, target))
LW_OSMESA_ENTRY(void, glClearNamedBufferSubData, (GLuint buffer, GLenum internalformat, GLintptr offset, GLsizeiptr size, GLenum format, GLenum type, const void *data), (buffer, internalformat, offset, size, format, type, data))
LW_OSMESA_ENTRY(void, glClearNamedFramebufferfv, (GLuint framebuffer, GLenum buffer, GLint drawbuffer, const GLfloat *value), (framebuffer, buffer, drawbuffer, value))
LW_OSMESA_ENTRY(void, glCopyNamedBufferSubData, (GLuint readBuffer, GLuint writeBuffer, GLintptr readOffset, GLintptr writeOffset, GLsizeiptr size), (readBuffer, writeBuffer, readOffset, writeOffset, size))
LW_OSMESA_ENTRY(void, glCreateBuffers, (GLsizei n, GLuint *buffers), (n, buffers))
LW_OSMESA_ENTRY(void, glCreateFramebuffers, (GLsizei n, GLuint *framebuffers), (n, framebuffers))
LW_OSMESA_ENTRY(void, glCreateRenderbuffers, (GLsizei n, GLuint *renderbuffers), (n, renderbuffers))
LW_OSMESA_ENTRY(void, glCreateTextures, (GLenum target, GLsizei n, GLuint *textures), (target, n, textures))
LW_OSMESA_ENTRY(void, glCreateVertexArrays, (GLsizei n, GLuint *arrays), (n, arrays))
LW_OSMESA_ENTRY(void, glEnableVertexArrayAttrib, (GLuint vaobj, GLuint index), (vaobj, index))
LW_OSMESA_ENTRY(void, glGetNamedBufferParameteri64v, (GLuint buffer, GLenum pname, GLint64 *params), (buffer, pname, params))
LW_OSMESA_ENTRY(void, glGetNamedBufferSubData, (GLuint buffer, GLintptr offset, GLsizeiptr size, void *data), (buffer, offset, size, data))
LW_OSMESA_ENTRY(void, glGetQueryObjectui64v, (GLuint id, GLenum pname, GLuint64 *params), (id, pname, params))
LW_OSMESA_ENTRY(void, glGetTextureImage, (GLuint texture, GLint level, GLenum format, GLenum type, GLsizei bufSize, void *pixels), (texture, level, format, type, bufSize, pixels))
LW_OSMESA_ENTRY(void, glNamedBufferStorage, (GLuint buffer, GLsizeiptr size, const void *data, GLbitfield flags), (buffer, size, data, flags))
LW_OSMESA_ENTRY(void, glNamedBufferSubData, (GLuint buffer, GLintptr offset, GLsizeiptr size, const void *data), (buffer, offset, size, data))
LW_OSMESA_ENTRY(void, glNamedFramebufferDrawBuffers, (GLuint framebuffer, GLsizei n, const GLenum *bufs), (framebuffer, n, bufs))
LW_OSMESA_ENTRY(void, glNamedFramebufferRenderbuffer, (GLuint framebuffer, GLenum attachment, GLenum renderbuffertarget, GLuint renderbuffer), (framebuffer, attachment, renderbuffertarget, renderbuffer))
LW_OSMESA_ENTRY(void, glNamedFramebufferTexture, (GLuint framebuffer, GLenum attachment, GLuint texture, GLint level), (framebuffer, attachment, texture, level))
LW_OSMESA_ENTRY(void, glNamedRenderbufferStorage, (GLuint renderbuffer, GLenum internalformat, GLsizei width, GLsizei height), (renderbuffer, internalformat, width, height))
LW_OSMESA_ENTRY(void, glQueryCounter, (GLuint id, GLenum target), (id, target))
LW_OSMESA_ENTRY(void, glTextureParameteri, (GLuint texture, GLenum pname, GLint param), (texture, pname, param))
LW_OSMESA_ENTRY(void, glTextureStorage2D, (GLuint texture, GLsizei levels, GLenum internalformat, GLsizei width, GLsizei height), (texture, levels, internalformat, width, height))
LW_OSMESA_ENTRY(void, glVertexArrayAttribBinding, (GLuint vaobj, GLuint attribindex, GLuint bindingindex), (vaobj, attribindex, bindingindex))
LW_OSMESA_ENTRY(void, glVertexArrayAttribFormat, (GLuint vaobj, GLuint attribindex, GLint size, GLenum type, GLboolean normalized, GLuint relativeoffset), (vaobj, attribindex, size, type, normalized, relativeoffset))
LW_OSMESA_ENTRY(void, glVertexArrayElementBuffer, (GLuint vaobj, GLuint buffer), (vaobj, buffer))
LW_OSMESA_ENTRY(void, glVertexArrayVertexBuffer, (GLuint vaobj, GLuint bindingindex, GLuint buffer, GLintptr offset, GLsizei stride), (vaobj, bindingindex, buffer, offset, stride))
