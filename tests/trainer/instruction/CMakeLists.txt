# Instruction network tests (trainer/instruction, trainer/apps/instruction_command.cc).
dodont_test(instruction_net_test SOURCES instruction_net_test.cc LIBS dodont::instruction
            LABELS unit trainer)
