#version 300 es
// Put ahead of version-less shader parts shared with the GL 4.5 passes (client/media/shaders/airlight.glsl)
// when the ES 3.0 client's shaders are assembled at build time (client/CMakeLists.txt): GLSL has no
// #include, and the assembled file is what glslangValidator checks and what is embedded.
precision highp float;
precision highp int;
precision highp sampler2D;
