# trainer/render/: MuJoCo offscreen rendering through EGL surfaceless (the instruction network's eyes).
find_package(OpenGL REQUIRED COMPONENTS EGL)

add_library(dodont_render STATIC renderer.cc)
add_library(dodont::render ALIAS dodont_render)
# Headers are included as "render/renderer.h".
target_include_directories(dodont_render PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_compile_features(dodont_render PUBLIC cxx_std_20)
# Exactly one GL provider: EGL (never OSMesa too, docs/facts/mujoco-rendering.md §2.1); MuJoCo comes
# through dodont::envs.
target_link_libraries(dodont_render PUBLIC dodont::envs OpenGL::EGL)
dodont_target_options(dodont_render)
