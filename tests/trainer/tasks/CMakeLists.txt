# Task tests (trainer/tasks <-> tests/trainer/tasks): the expert, goal tasks and the controller.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
find_package(nlohmann_json REQUIRED)
dodont_test(dodont_goals_expert_test SOURCES goals_expert_test.cc
            LIBS dodont::tasks dodont::dodont opencv_core opencv_imgcodecs
                 nlohmann_json::nlohmann_json
            LABELS unit trainer)
target_include_directories(dodont_goals_expert_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
