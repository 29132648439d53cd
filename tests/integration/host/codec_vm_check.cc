// codec_vm_check: the MIT codec (dodont::host) against can-utils as independent peers on a real
// SocketCAN link. `rx` decodes frames that cansend wrote and compares them with values worked out
// by hand from the documented layout; `tx` sends codec-packed frames that candump must log with the
// exact bytes the payload expects.
//   codec_vm_check rx IFACE      (waits for the 9 frames host_payload.sh sends, in order)
//   codec_vm_check tx IFACE      (sends 10 frames, then exits)
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "can_check.h"
#include "protocol/mit/codec.h"

namespace {

using namespace dodont;
using dodont::vmtest::Checks;

Checks checks("codec_vm_check");

// The firmware's field map in double precision, written out from the layout (not the codec's).
double field(uint32_t raw, double max, int bits, bool symmetric) {
  const double lo = symmetric ? -max : 0.0;
  return lo + (symmetric ? 2.0 * max : max) * raw / ((1u << bits) - 1);
}

bool near(double got, double want, double range) {
  return std::fabs(got - want) <= 1e-6 * range;
}

std::string hex(const uint8_t* d, int n) {
  std::string s;
  char b[4];
  for (int i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02X", d[i]);
    s += b;
  }
  return s;
}

// One frame from cansend, within 5 s (TCG is slow); false with a printed reason otherwise.
bool next_frame(int fd, canfd_frame* f, const char* what) {
  *f = canfd_frame{};
  const ssize_t n = vmtest::recv_within(fd, f, sizeof *f, 5000);
  return checks.check(std::string("received ") + what, n == CAN_MTU,
                      n < 0 ? vmtest::errno_text(errno) : "size " + std::to_string(n));
}

// A reply frame: raw fields exact, physical values against the hand-computed map.
void check_reply(int fd, const char* what, uint8_t len, uint8_t id, uint16_t p, uint16_t v,
                 uint16_t t, uint8_t byte6, uint8_t err) {
  canfd_frame f{};
  if (!next_frame(fd, &f, what)) return;
  const mit::Ranges r;  // the codec's defaults: p 12.5, v 65, t 18
  mit::ReplyRaw raw;
  mit::Reply rep;
  const bool ok_raw = mit::unpack_reply(f.data, f.len, &raw);
  const bool ok = mit::unpack_reply(r, f.data, f.len, &rep);
  char detail[200];
  std::snprintf(detail, sizeof detail,
                "len %d id %d p 0x%04X v 0x%03X t 0x%03X b6 0x%02X err %d; p %.6f v %.5f t %.5f",
                raw.len, raw.motor_id, raw.p, raw.v, raw.t, raw.byte6, raw.error_code, rep.p, rep.v,
                rep.t);
  checks.check(std::string(what) + ": id 0x000 and raw fields",
               f.can_id == mit::kHostId && ok_raw && raw.len == len && raw.motor_id == id &&
                   raw.p == p && raw.v == v && raw.t == t && (len < 7 || raw.byte6 == byte6) &&
                   (len < 8 || raw.error_code == err),
               detail);
  checks.check(
      std::string(what) + ": p, v, t in physical units",
      ok && rep.motor_id == id && rep.len == len && near(rep.p, field(p, 12.5, 16, true), 25) &&
          near(rep.v, field(v, 65, 12, true), 130) && near(rep.t, field(t, 18, 12, true), 36),
      detail);
}

void check_special(int fd, const char* what, mit::FrameKind want) {
  canfd_frame f{};
  if (!next_frame(fd, &f, what)) return;
  const mit::FrameKind got = mit::classify_frame(f.data, f.len);
  checks.check(std::string(what) + " classified " + mit::frame_kind_name(want), got == want,
               std::string("got ") + mit::frame_kind_name(got) + " for " + hex(f.data, f.len));
}

int run_rx(const char* ifname) {
  vmtest::Fd s = vmtest::open_raw(ifname, false);
  if (!checks.check("CAN_RAW socket bound", s.ok())) return checks.finish();
  std::printf("codec_vm_check: listening on %s\n", ifname);
  std::fflush(stdout);
  // 000#01123456789A1903: motor 1, p 0x1234, v 0x567, t 0x89A, temperature 25, error 3.
  check_reply(s.get(), "8-byte reply", 8, 1, 0x1234, 0x567, 0x89A, 0x19, 3);
  // 000#02FFFFFFF00028: motor 2 at +p_max, +v_max, t raw 0 (-t_max), byte 6 = 0x28.
  check_reply(s.get(), "7-byte reply", 7, 2, 0xFFFF, 0xFFF, 0x000, 0x28, 0);
  // 000#030000000FFF: motor 3 at -p_max, -v_max, t raw 0xFFF (+t_max).
  check_reply(s.get(), "6-byte reply", 6, 3, 0x0000, 0x000, 0xFFF, 0, 0);
  canfd_frame f{};
  if (next_frame(s.get(), &f, "5-byte reply")) {
    mit::ReplyRaw raw;
    checks.check("5-byte reply rejected", !mit::unpack_reply(f.data, f.len, &raw));
  }
  check_special(s.get(), "001#FFFFFFFFFFFFFFFC", mit::FrameKind::kEnterMotorMode);
  check_special(s.get(), "001#FFFFFFFFFFFFFFFD", mit::FrameKind::kExitMotorMode);
  check_special(s.get(), "001#FFFFFFFFFFFFFFFE", mit::FrameKind::kSetZero);
  check_special(s.get(), "001#FFFFFFFFFFFFFF (7 bytes)", mit::FrameKind::kMalformed);
  // 001#8A3C7B0147333838: a setpoint p 0x8A3C, v 0x7B0, kp 0x147, kd 0x333, t 0x838.
  if (next_frame(s.get(), &f, "command 8A3C7B0147333838")) {
    const mit::CommandRaw c = mit::unpack_command(f.data);
    const mit::Command d = mit::dequantize(mit::Ranges{}, c);
    char detail[160];
    std::snprintf(detail, sizeof detail, "p 0x%04X v 0x%03X kp 0x%03X kd 0x%03X t 0x%03X", c.p, c.v,
                  c.kp, c.kd, c.t);
    checks.check("command fields unpacked",
                 mit::classify_frame(f.data, f.len) == mit::FrameKind::kCommand && c.p == 0x8A3C &&
                     c.v == 0x7B0 && c.kp == 0x147 && c.kd == 0x333 && c.t == 0x838,
                 detail);
    checks.check("command dequantised", near(d.p, field(0x8A3C, 12.5, 16, true), 25) &&
                                            near(d.v, field(0x7B0, 65, 12, true), 130) &&
                                            near(d.kp, field(0x147, 500, 12, false), 500) &&
                                            near(d.kd, field(0x333, 5, 12, false), 5) &&
                                            near(d.t, field(0x838, 18, 12, true), 36));
  }
  checks.check("nothing else arrived", vmtest::silent(s.get(), 200));
  return checks.finish();
}

bool send(int fd, uint32_t id, const uint8_t* data, uint8_t len) {
  canfd_frame f{};
  f.can_id = id;
  f.len = len;
  std::memcpy(f.data, data, len);
  return write(fd, &f, CAN_MTU) == CAN_MTU;
}

// Packs `c` with the default ranges and sends it to motor `id`.
void send_command(int fd, uint32_t id, const mit::Command& c, const char* what) {
  uint8_t d[mit::kCommandLen];
  checks.check(std::string("packed and sent ") + what,
               mit::pack_command(mit::Ranges{}, c, d) && send(fd, id, d, mit::kCommandLen));
}

int run_tx(const char* ifname) {
  vmtest::Fd s = vmtest::open_raw(ifname, false);
  if (!checks.check("CAN_RAW socket bound", s.ok())) return checks.finish();
  send_command(s.get(), 1, {0, 0, 0, 0, 0}, "zero command");
  send_command(s.get(), 2, {12.5f, 65, 500, 5, 18}, "every field at its maximum");
  send_command(s.get(), 3, {-12.5f, -65, 0, 0, -18}, "every field at its minimum");
  send_command(s.get(), 4, {100, -1000, 250, 2.5f, -100}, "saturating command");
  send_command(s.get(), 5, {1.0f, -2.5f, 40, 1, 0.5f}, "setpoint");
  uint8_t d[8] = {};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  checks.check(
      "NaN command refused, bytes untouched",
      !mit::pack_command(mit::Ranges{}, {nan, 0, 0, 0, 0}, d) && hex(d, 8) == "0000000000000000");
  checks.check("enter/exit/zero sent", send(s.get(), 6, mit::kEnterMotorModeFrame, 8) &&
                                           send(s.get(), 6, mit::kExitMotorModeFrame, 8) &&
                                           send(s.get(), 6, mit::kSetZeroFrame, 8));
  mit::ReplyRaw rr;
  rr.motor_id = 7;
  rr.p = 0x1234;
  rr.v = 0x567;
  rr.t = 0x89A;
  rr.byte6 = 0x19;
  rr.error_code = 2;
  uint8_t r8[8] = {}, r6[8] = {};
  checks.check("replies packed and sent",
               mit::pack_reply(rr, 8, r8) == 8 && mit::pack_reply(rr, 6, r6) == 6 &&
                   send(s.get(), mit::kHostId, r8, 8) && send(s.get(), mit::kHostId, r6, 6));
  return checks.finish();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "rx" && std::string(argv[1]) != "tx")) {
    std::fprintf(stderr, "usage: codec_vm_check rx|tx IFACE\n");
    return 2;
  }
  return std::string(argv[1]) == "rx" ? run_rx(argv[2]) : run_tx(argv[2]);
}
