# trainer/evaluation/: skill evaluation (coverage, safe coverage, task returns of deterministic
# trajectories) and its plots.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(dodont_evaluation STATIC evaluate.cc plots.cc)
add_library(dodont::evaluation ALIAS dodont_evaluation)
target_include_directories(dodont_evaluation PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_evaluation PUBLIC dodont::checkpoint
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(dodont_evaluation SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
dodont_target_options(dodont_evaluation)
