// Writes the committed golden inputs of runner_replay_bitexact: the model and a feedback log of
// the cheetah's six motors on two buses (replies every 2 ms, plus malformed, unknown and saturated
// frames). Run once by hand; the test only reads the files: runner_golden_gen OUT_DIR
#include <cstdio>
#include <string>

#include "can/candump_log.h"
#include "protocol/mit/codec.h"
#include "runner_models.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: runner_golden_gen OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const std::vector<uint8_t> model = dodont::testing::runner_test_model(true, 0.0f);
  std::FILE* f = std::fopen((dir + "/runner_golden.ddnt").c_str(), "wb");
  if (f == nullptr || std::fwrite(model.data(), 1, model.size(), f) != model.size()) return 1;
  std::fclose(f);
  dodont::can::CandumpWriter log;
  std::string error;
  if (!log.open(dir + "/runner_feedback.log", &error)) return 1;
  const int64_t t0 = 1704067200LL * 1000000000LL;
  uint32_t x = 12345;              // LCG: portable and fixed
  for (int k = 0; k < 400; ++k) {  // 0.8 s at 2 ms
    for (int m = 1; m <= 6; ++m) {
      x = x * 1103515245u + 12345u;
      dodont::mit::ReplyRaw r;
      r.motor_id = static_cast<uint8_t>((m - 1) % 3 + 1);  // cheetah: ids 1..3 on each bus
      // slow triangle waves plus noise, larger swings in the second half (the scorer reacts)
      const int tri = (k * (m + 2)) % 400;
      const int amp = k < 200 ? 600 : 6000;
      r.p = static_cast<uint16_t>(32768 + (tri < 200 ? tri : 400 - tri) * amp / 200 - amp / 2 +
                                  static_cast<int>((x >> 16) % 64));
      r.v = static_cast<uint16_t>(2048 + static_cast<int>((x >> 8) % 400) - 200);
      r.t = static_cast<uint16_t>(2048 + static_cast<int>(x % 100) - 50);
      dodont::can::CanFrame fr;
      fr.id = 0;
      fr.len = static_cast<uint8_t>(6 + (m % 3));
      dodont::mit::pack_reply(r, fr.len, fr.data);
      if (k == 50 && m == 2) fr.len = 5;                      // malformed
      if (k == 60 && m == 3) fr.data[0] = 9;                  // unknown motor id
      if (k == 70 && m == 4) fr.data[1] = fr.data[2] = 0xFF;  // saturated position
      if (k == 80 && m == 5) fr.id = 0x55;                    // another node
      log.write(fr, t0 + int64_t{k} * 2000000 + m * 100000, m <= 3 ? "can0" : "can1");
    }
  }
  return log.close(&error) ? 0 : 1;
}
