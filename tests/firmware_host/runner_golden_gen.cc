// Writes the committed golden inputs of runner_replay_bitexact: the model and a feedback log of
// the cheetah's six motors on two buses (replies every 2 ms, plus malformed, unknown and saturated
// frames). Run once by hand; the test only reads the files: runner_golden_gen OUT_DIR
// With a second argument `body`: runner_body_golden.ddnt (a policy that observes the root joints,
// runner_body_model) and runner_body_feedback.log, the same replies plus the body-state node's
// two classic frames per 2 ms sample on can0 (cheetah.json's layout), starting late (the
// replay waits), one lost sample (tolerated), then a repeated sample (damping from there on).
// With `servo`: runner_servo_golden.ddnt only (runner_servo_model, servo action mode), replayed
// over runner_feedback.log.
#include <cstdio>
#include <string>

#include "can/candump_log.h"
#include "protocol/body_state/codec.h"
#include "protocol/mit/codec.h"
#include "runner_models.h"

int main(int argc, char** argv) {
  const bool body = argc == 3 && std::string(argv[2]) == "body";
  const bool servo = argc == 3 && std::string(argv[2]) == "servo";
  if (argc != 2 && !body && !servo) {
    std::fprintf(stderr, "usage: runner_golden_gen OUT_DIR [body|servo]\n");
    return 2;
  }
  const std::string dir = argv[1];
  if (servo) {
    const std::vector<uint8_t> m = dodont::testing::runner_servo_model();
    std::FILE* sf = std::fopen((dir + "/runner_servo_golden.ddnt").c_str(), "wb");
    if (sf == nullptr || std::fwrite(m.data(), 1, m.size(), sf) != m.size()) return 1;
    return std::fclose(sf) == 0 ? 0 : 1;
  }
  const std::vector<uint8_t> model = body ? dodont::testing::runner_body_model(true, 0.0f)
                                          : dodont::testing::runner_test_model(true, 0.0f);
  const std::string prefix = body ? "/runner_body_" : "/runner_";
  std::FILE* f = std::fopen((dir + prefix + "golden.ddnt").c_str(), "wb");
  if (f == nullptr || std::fwrite(model.data(), 1, model.size(), f) != model.size()) return 1;
  std::fclose(f);
  dodont::can::CandumpWriter log;
  std::string error;
  if (!log.open(dir + prefix + "feedback.log", &error)) return 1;
  // cheetah.json's body_state node: ids 0x100, 0x101, Data ID 0x0D00, six fields
  dodont::body_state::Layout layout;
  layout.base_id = 0x100;
  layout.data_id = 0x0D00;
  layout.field_count = 6;
  const double range[6] = {200, 5, 64, 40, 20, 80};
  uint8_t counter = 0;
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
    if (!body || k < 5) continue;  // the node starts 10 ms late
    dodont::body_state::Sample s;
    const double t = k * 0.002;
    const double value[6] = {1.2 * t, 0.05 * (k % 50) / 50.0 - 0.02, 0.3 * t,
                             1.2,     0.1 * ((k % 20) - 10) / 10.0,  0.3};
    for (int i = 0; i < 6; ++i)
      s.value[static_cast<size_t>(i)] = dodont::body_state::to_raw(value[i], range[i]);
    s.counter = counter;
    if (k != 300) counter = static_cast<uint8_t>((counter + 1) % 15);  // k 301 repeats k 300
    if (k == 150) continue;                                            // one sample lost
    dodont::can::CanFrame frames[2];
    dodont::body_state::pack(layout, s, frames);
    for (int j = 0; j < 2; ++j) {
      log.write(frames[j], t0 + int64_t{k} * 2000000 + 50000 + j * 20000, "can0");
    }
  }
  return log.close(&error) ? 0 : 1;
}
