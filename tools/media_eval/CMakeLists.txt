# Participating media, error against run time, one command (issue 7): `ninja -C <build> media-eval`.
# lightwire-media-eval renders the converged single-scattering reference (exact volumetric shadows,
# server/reference/media_single_scattering.*) and the GPU passes of client/media, and writes
# <build>/media_eval/<scene>/media_eval.csv; plot_media_eval.py writes media_eval.png and media_eval.md
# (the README table) beside it; with --multiple-spp also the LPV multiple scattering (Paper III) against
# the path-traced multiple scattering, media_eval_lpv.csv and media_eval_lpv.md. Desktop GL 4.5 (headless EGL): llvmpipe on CI, the GPU machine for real timings.
add_library(lightwire_media_reference STATIC
  ${PROJECT_SOURCE_DIR}/server/reference/media_single_scattering.cpp
  ${PROJECT_SOURCE_DIR}/server/reference/media_path_tracer.cpp)
target_link_libraries(lightwire_media_reference PUBLIC lightwire_raytrace TBB::tbb PRIVATE lightwire_warnings)

add_executable(lightwire-media-eval media_eval.cpp)
target_link_libraries(lightwire-media-eval PRIVATE lightwire_media lightwire_media_reference CLI11::CLI11 lightwire_warnings)

configure_file(plot_media_eval.py ${CMAKE_BINARY_DIR}/lightwire-media-eval-plot COPYONLY)
set(_media_eval_out ${CMAKE_BINARY_DIR}/media_eval)
# fog (its own medium) and cornell with a grey medium of optical thickness ~1 across the box
# (sigma_a 0.1, sigma_s 0.4 per metre), its spot light casting volumetric shadows.
add_custom_target(media-eval
  COMMAND $<TARGET_FILE:lightwire-media-eval> --scene ${CMAKE_BINARY_DIR}/scenes/fog/fog.gltf --out ${_media_eval_out}/fog
          --multiple-spp 1024 --lpv-resolutions 16 32 --lpv-iterations 4 8 16 32 64
  COMMAND /usr/bin/python3 ${CMAKE_BINARY_DIR}/lightwire-media-eval-plot ${_media_eval_out}/fog/media_eval.csv
  # The fog with Henyey-Greenstein g = 0.6: what the isotropic light volume costs against the HG reference.
  COMMAND $<TARGET_FILE:lightwire-media-eval> --scene ${CMAKE_BINARY_DIR}/scenes/fog/fog.gltf --phase-g 0.6
          --out ${_media_eval_out}/fog_hg0.6
  COMMAND /usr/bin/python3 ${CMAKE_BINARY_DIR}/lightwire-media-eval-plot ${_media_eval_out}/fog_hg0.6/media_eval.csv
  COMMAND $<TARGET_FILE:lightwire-media-eval> --scene ${CMAKE_BINARY_DIR}/scenes/cornell/cornell.gltf --add-medium 0.1 0.4
          --out ${_media_eval_out}/cornell --multiple-spp 1024 --lpv-resolutions 16 32 --lpv-iterations 4 8 16 32 64
  COMMAND /usr/bin/python3 ${CMAKE_BINARY_DIR}/lightwire-media-eval-plot ${_media_eval_out}/cornell/media_eval.csv
  DEPENDS lightwire-media-eval lightwire-scenes USES_TERMINAL VERBATIM)
