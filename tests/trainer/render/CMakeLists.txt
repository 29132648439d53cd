# Rendering tests (trainer/render).
dodont_test(render_test SOURCES renderer_test.cc LIBS dodont::render LABELS unit trainer)
