# trainer/video/: OpenCV video reading and writing, frame-pair datasets, random-shift input.
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)

add_library(dodont_video STATIC video_io.cc pair_dataset.cc)
add_library(dodont::video ALIAS dodont_video)
# Headers are included as "video/video_io.h".
target_include_directories(dodont_video PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_compile_features(dodont_video PUBLIC cxx_std_20)
target_link_libraries(dodont_video PUBLIC opencv_core opencv_imgproc opencv_videoio)
target_include_directories(dodont_video SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
dodont_target_options(dodont_video)
