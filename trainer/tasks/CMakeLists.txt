# trainer/tasks/: SAC on a task reward: the task expert (Do/Don't videos), goal tasks, zero-shot
# goal reaching with phi and the hierarchical goal controller.
add_library(dodont_tasks STATIC expert.cc goals.cc sac_task.cc)
add_library(dodont::tasks ALIAS dodont_tasks)
target_include_directories(dodont_tasks PUBLIC ${PROJECT_SOURCE_DIR}/trainer)
target_link_libraries(dodont_tasks PUBLIC dodont::checkpoint PRIVATE dodont::metadata)
dodont_target_options(dodont_tasks)
