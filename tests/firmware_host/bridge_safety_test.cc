// The bridge's safety checks alone (firmware_host/bridge/safety/): the watchdogs' verdicts at their
// boundaries and the encoder plausibility rule on hand-made replies. bridge_test.cc checks what
// the bridge does with them (damping, disabling, events).
#include <gtest/gtest.h>

#include "bridge/safety/encoder_check.h"
#include "bridge/safety/watchdog.h"
#include "protocol/mit/codec.h"

namespace dodont::bridge {
namespace {

TEST(FeedbackWatchdog, ReplyTimeoutThenBusLostStrictlyAfterTheirBounds) {
  const profile::Timing t;  // reply_timeout 6 ms, bus_lost 100 ms
  EXPECT_EQ(feedback_watchdog(0, t), FeedbackAge::kFresh);
  EXPECT_EQ(feedback_watchdog(6000000, t), FeedbackAge::kFresh);
  EXPECT_EQ(feedback_watchdog(6000001, t), FeedbackAge::kTimedOut);
  EXPECT_EQ(feedback_watchdog(100000000, t), FeedbackAge::kTimedOut);
  EXPECT_EQ(feedback_watchdog(100000001, t), FeedbackAge::kLost);
}

TEST(SetpointWatchdog, StaleAfterTheTimeoutThenExitAfterTheExitDelay) {
  const profile::Timing t;  // setpoint_timeout 6 ms, setpoint_exit 500 ms
  EXPECT_EQ(setpoint_watchdog(6000000, 0, false, 0, t), SetpointAge::kFresh);
  EXPECT_EQ(setpoint_watchdog(6000001, 0, false, 0, t), SetpointAge::kGoesStale);
  EXPECT_EQ(setpoint_watchdog(506000001, 0, true, 6000001, t), SetpointAge::kStillStale);
  EXPECT_EQ(setpoint_watchdog(506000002, 0, true, 6000001, t), SetpointAge::kExit);
}

// Replies of a motor with p_max 12.5 rad (16 bits) and v_max 65 rad/s (12 bits), 2 ms apart.
struct Motor {
  profile::EncoderChecks ec;  // defaults: cheetah.json's values
  mit::Ranges r;
  EncoderTrack track;
  mit::CommandRaw sent{};
  int64_t t = 1000000000;
  EncoderVerdict reply(float p, float v, bool active = true) {
    mit::ReplyRaw raw{};
    raw.p = static_cast<uint16_t>(mit::float_to_uint(p, -r.p_max, r.p_max, mit::kPositionBits));
    raw.v = static_cast<uint16_t>(mit::float_to_uint(v, -r.v_max, r.v_max, mit::kVelocityBits));
    t += 2000000;
    return check_encoder_reply(ec, r, 2000000, sent, raw, t, active, &track);
  }
};

TEST(EncoderCheck, AJumpNoMotorCanMakeIsImplausibleAtOnceWhileActive) {
  Motor m;
  EXPECT_EQ(m.reply(0.0f, 0.0f).fault, EncoderFault::kNone);  // the first reply: nothing to compare
  EXPECT_EQ(m.reply(0.05f, 25.0f).fault, EncoderFault::kNone);  // 0.05 rad in 2 ms at 25 rad/s
  // 1 rad in 2 ms: more than v_max * dt + margin = 0.13 + 0.02 rad
  const EncoderVerdict v = m.reply(1.05f, 25.0f);
  EXPECT_EQ(v.fault, EncoderFault::kImplausible);
  EXPECT_TRUE(v.inconsistent);
  EXPECT_NEAR(v.detail, 1000, 2);  // the jump in mrad
  Motor idle;                      // the same replies while not active: counted, never a fault
  idle.reply(0.0f, 0.0f, false);
  const EncoderVerdict w = idle.reply(1.0f, 0.0f, false);
  EXPECT_EQ(w.fault, EncoderFault::kNone);
  EXPECT_TRUE(w.inconsistent);
}

TEST(EncoderCheck, FiveInconsistentVelocitiesInTheWindowAreImplausible) {
  Motor m;
  m.reply(0.0f, 0.0f);
  // Moving 0.02 rad per 2 ms (10 rad/s) while reporting 0: |dp/dt - v| = 10 > 5 rad/s.
  for (int k = 1; k <= 4; ++k) {
    const EncoderVerdict v = m.reply(0.02f * static_cast<float>(k), 0.0f);
    EXPECT_TRUE(v.inconsistent) << k;
    EXPECT_EQ(v.fault, EncoderFault::kNone) << k;
  }
  const EncoderVerdict v = m.reply(0.1f, 0.0f);
  EXPECT_EQ(v.fault, EncoderFault::kImplausible);
  EXPECT_EQ(v.detail, 5);
}

TEST(EncoderCheck, AFrozenCodeWhileTheTargetMovesIsStuckButAHeldPoseIsNot) {
  Motor held;  // target and shaft still: never stuck
  held.sent.kp = 100;
  for (int k = 0; k < 40; ++k) EXPECT_EQ(held.reply(0.3f, 0.0f).fault, EncoderFault::kNone);
  Motor m;
  m.sent.kp = 100;
  m.sent.p = static_cast<uint16_t>(mit::float_to_uint(0.3f, -12.5f, 12.5f, mit::kPositionBits));
  m.reply(0.3f, 0.0f);  // the code freezes at 0.3 rad with the target there
  m.sent.p = static_cast<uint16_t>(mit::float_to_uint(0.6f, -12.5f, 12.5f, mit::kPositionBits));
  EncoderVerdict v;
  for (int k = 1; k <= 25; ++k) {
    v = m.reply(0.3f, 0.0f);
    if (k < 25) {
      EXPECT_EQ(v.fault, EncoderFault::kNone) << k;
    }
  }
  EXPECT_EQ(v.fault, EncoderFault::kStuck);  // 25 identical codes, target moved 0.3 > 0.1 rad
  EXPECT_EQ(v.detail, 25);
}

}  // namespace
}  // namespace dodont::bridge
