// Exit status of the robot-host programs (dodont-bridge, dodont-run): one convention, so an
// operator script can tell a finished run from a refused start, a fault and an e-stop.
#pragma once

namespace dodont::bridge {

inline constexpr int kExitOk = 0;       // finished: end of input, --duration, a replay
inline constexpr int kExitUsage = 1;    // bad arguments, profile, model, interface or input
inline constexpr int kExitFault = 2;    // bus fault, enable failed, motors not answering
inline constexpr int kExitStopped = 3;  // latched e-stop (SIGINT / SIGTERM, an `estop` line)

// The line both programs print in --help.
inline constexpr const char* kExitHelp =
    "Exit codes: 0 finished, 1 bad arguments or input, 2 bus fault / enable failed / motor "
    "silent, 3 e-stop (SIGINT/SIGTERM).";

}  // namespace dodont::bridge
