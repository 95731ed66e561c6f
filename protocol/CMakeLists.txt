# lightwire_protocol: wire format (framing, messages, quantisation, delta encoding); no sockets.
add_library(lightwire_protocol STATIC
  bitstream.cpp
  frame.cpp
  messages.cpp
  quantize.cpp
)
# Optional per-frame compression (kCapabilityZstd): Debian's libzstd-dev.
find_package(zstd REQUIRED)
target_link_libraries(lightwire_protocol
  PUBLIC lightwire_shared glm::glm
  PRIVATE lightwire_warnings zstd::libzstd_shared
)
# No fused multiply-add in float -> code arithmetic: an FMA once changed wire bytes across CPUs
# (CONVENTIONS.md, mas-bandwidth/serialize). PRIVATE is enough because every float computation that
# decides a code lives in this library's .cpp files (quantize.cpp, bitstream.cpp); the headers hold only
# integer bit packing, so consumers' flags cannot change the bytes.
target_compile_options(lightwire_protocol PRIVATE -ffp-contract=off)
