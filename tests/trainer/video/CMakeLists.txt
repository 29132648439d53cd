# Video and frame-pair dataset tests (trainer/video).
dodont_test(video_test SOURCES video_test.cc LIBS dodont::video LABELS unit trainer)
