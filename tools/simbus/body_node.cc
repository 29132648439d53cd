// The emulated body-state node (see body_node.h).
#include "body_node.h"

#include <algorithm>
#include <cmath>

namespace dodont::simbus {
namespace {

// "NAME:i" -> NAME and i; false when there is no trailing ":<digits>".
bool split_index(const std::string& s, std::string* name, int* index) {
  const size_t colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size()) return false;
  int v = 0;
  for (size_t k = colon + 1; k < s.size(); ++k) {
    if (s[k] < '0' || s[k] > '9' || v > 1000) return false;
    v = v * 10 + (s[k] - '0');
  }
  *name = s.substr(0, colon);
  *index = v;
  return true;
}

bool scalar_joint(const mjModel* m, int j) {
  return j >= 0 && (m->jnt_type[j] == mjJNT_HINGE || m->jnt_type[j] == mjJNT_SLIDE);
}

}  // namespace

bool bind_body_field(const mjModel* m, const std::string& name, BodyFieldBinding* out,
                     std::string* error) {
  const auto fail = [&](const std::string& why) {
    *error = "body_state field '" + name + "': " + why;
    return false;
  };
  const size_t colon = name.find(':');
  if (colon == std::string::npos) return fail("expected KIND:NAME");
  const std::string kind = name.substr(0, colon), rest = name.substr(colon + 1);
  if (kind == "q" || kind == "qd") {
    const int j = mj_name2id(m, mjOBJ_JOINT, rest.c_str());
    if (!scalar_joint(m, j)) return fail("the model has no hinge or slide joint '" + rest + "'");
    out->source = kind == "q" ? BodySource::kQpos : BodySource::kQvel;
    out->index = kind == "q" ? m->jnt_qposadr[j] : m->jnt_dofadr[j];
    return true;
  }
  if (kind == "upright") {
    const int b = mj_name2id(m, mjOBJ_BODY, rest.c_str());
    if (b < 0) return fail("the model has no body '" + rest + "'");
    out->source = BodySource::kUpright;
    out->index = 9 * b + 8;  // xmat zz: the body's z axis on the world's
    return true;
  }
  if (kind == "act") {
    const int a = mj_name2id(m, mjOBJ_ACTUATOR, rest.c_str());
    if (a < 0 || m->actuator_dyntype[a] == mjDYN_NONE) {
      return fail("the model has no stateful actuator '" + rest + "'");
    }
    out->source = BodySource::kAct;
    out->index = a - (m->nu - m->na);  // MuJoCo keeps the stateful actuators last
    return true;
  }
  std::string target;
  int i = 0;
  if (kind == "xpos") {
    if (!split_index(rest, &target, &i) || i > 2) return fail("expected xpos:BODY_OR_GEOM:0..2");
    const int g = mj_name2id(m, mjOBJ_GEOM, target.c_str());
    const int b = mj_name2id(m, mjOBJ_BODY, target.c_str());
    if (g < 0 && b < 0) return fail("the model has no geom or body '" + target + "'");
    out->source = g >= 0 ? BodySource::kGeomXpos : BodySource::kXpos;
    out->index = 3 * (g >= 0 ? g : b) + i;
    return true;
  }
  if (kind == "sensor" || (kind == "asinh" && rest.rfind("sensor:", 0) == 0)) {
    const std::string s = kind == "sensor" ? rest : rest.substr(7);
    if (!split_index(s, &target, &i)) return fail("expected sensor:NAME:i");
    const int id = mj_name2id(m, mjOBJ_SENSOR, target.c_str());
    if (id < 0 || i >= m->sensor_dim[id]) return fail("the model has no such sensor element");
    out->source = kind == "sensor" ? BodySource::kSensor : BodySource::kAsinhSensor;
    out->index = m->sensor_adr[id] + i;
    return true;
  }
  return fail("'" + kind + "' is not a state the node can estimate");
}

double read_body_field(const mjModel*, const mjData* d, const BodyFieldBinding& b) {
  switch (b.source) {
    case BodySource::kQpos:
      return d->qpos[b.index];
    case BodySource::kQvel:
      return d->qvel[b.index];
    case BodySource::kXpos:
      return d->xpos[b.index];
    case BodySource::kGeomXpos:
      return d->geom_xpos[b.index];
    case BodySource::kSensor:
      return d->sensordata[b.index];
    case BodySource::kAsinhSensor:
      return std::asinh(d->sensordata[b.index]);
    case BodySource::kUpright:
      return d->xmat[b.index];
    case BodySource::kAct:
      return d->act[b.index];
  }
  return 0;
}

bool BodyNode::configure(const mjModel* m, const profile::BodyStateNode& node, bool ideal,
                         uint64_t seed, std::string* error) {
  present_ = node.present;
  if (!present_) return true;
  model_ = m;
  node_ = node;
  ideal_ = ideal;
  if (!body_state::valid_layout(node.layout) || node.sample_period_ns() <= 0) {
    *error = "body_state: the node's layout or rate cannot be framed";
    return false;
  }
  for (int k = 0; k < node.field_count(); ++k) {
    if (!bind_body_field(m, node.fields[static_cast<size_t>(k)].name,
                         &bind_[static_cast<size_t>(k)], error)) {
      return false;
    }
  }
  period_ns_ = node.sample_period_ns();
  const double latency_steps = static_cast<double>(node.sim_latency_ns) * 1e-9 / m->opt.timestep;
  if (!ideal && latency_steps > kHistory - 2) {
    *error = "body_state: sim_latency_us is longer than the emulation keeps (" +
             std::to_string(kHistory - 2) + " physics steps)";
    return false;
  }
  rng_.seed(seed ^ 0xB0D7u);
  return true;
}

void BodyNode::reset(const mjData* d) {
  head_ = count_ = 0;
  have_previous_ = was_frozen_ = was_stale_ = false;
  record(d);
}

void BodyNode::record(const mjData* d) {
  if (!present_) return;
  Record& r = history_[static_cast<size_t>(head_)];
  r.time = d->time;
  for (int k = 0; k < node_.field_count(); ++k) {
    r.value[static_cast<size_t>(k)] = read_body_field(model_, d, bind_[static_cast<size_t>(k)]);
  }
  head_ = (head_ + 1) % kHistory;
  count_ = std::min(count_ + 1, kHistory);
}

void BodyNode::start(int64_t now_ns) {
  next_due_ns_ = present_ ? now_ns : INT64_MAX;
}

const BodyNode::Record& BodyNode::delayed() const {
  const auto at = [&](int back) -> const Record& {
    return history_[static_cast<size_t>((head_ - 1 - back + 2 * kHistory) % kHistory)];
  };
  if (ideal_ || node_.sim_latency_ns <= 0) return at(0);
  // The newest record at or before now - latency (the oldest kept when none is that old).
  const double want = at(0).time - static_cast<double>(node_.sim_latency_ns) * 1e-9;
  for (int back = 0; back < count_; ++back) {
    if (at(back).time <= want + 1e-9) return at(back);
  }
  return at(count_ - 1);
}

double BodyNode::true_value(int k) const {
  return history_[static_cast<size_t>((head_ - 1 + kHistory) % kHistory)]
      .value[static_cast<size_t>(k)];
}

int BodyNode::poll(int64_t now_ns, const BodyFaults& faults, can::CanFrame* out) {
  if (!present_ || count_ == 0 || now_ns < next_due_ns_) return 0;
  // One sample per poll; a poll late by whole periods skips them (their counters too, as a node
  // that sent them into a dead bus would).
  const int64_t periods = (now_ns - next_due_ns_) / period_ns_;
  next_due_ns_ += (periods + 1) * period_ns_;
  counter_ = static_cast<uint8_t>((counter_ + periods) % body_state::kCounterModulo);
  ++counters_.samples;

  body_state::Sample s;
  const Record& r = delayed();
  for (int k = 0; k < node_.field_count(); ++k) {
    const profile::BodyField& f = node_.fields[static_cast<size_t>(k)];
    double v = r.value[static_cast<size_t>(k)];
    if (!ideal_) {
      v += f.sim_bias;
      if (f.sim_noise_std > 0) v += std::normal_distribution<double>(0.0, f.sim_noise_std)(rng_);
    }
    s.value[static_cast<size_t>(k)] = body_state::to_raw(v, f.range);
  }
  if (faults.frozen) {
    if (!was_frozen_) frozen_ = s;
    for (int k = 0; k < node_.field_count(); ++k) s.value[k] = frozen_.value[k];
  }
  was_frozen_ = faults.frozen;
  if (faults.stale_counter && !was_stale_) stale_counter_ = counter_;
  was_stale_ = faults.stale_counter;
  s.counter = faults.stale_counter ? stale_counter_ : counter_;
  counter_ = static_cast<uint8_t>((counter_ + 1) % body_state::kCounterModulo);

  const int n = body_state::pack(node_.layout, s, out);
  if (faults.torn && have_previous_ && n > 1) {
    // Frame 0 of this sample, the rest of the previous one: one sample of two counters.
    can::CanFrame old[body_state::kMaxClassicFrames];
    body_state::pack(node_.layout, previous_, old);
    for (int k = 1; k < n; ++k) out[k] = old[k];
  }
  previous_ = s;
  have_previous_ = true;
  const bool faulted = faults.frozen || faults.stale_counter || faults.bad_crc || faults.torn;
  int kept = 0;
  for (int k = 0; k < n; ++k) {
    if (faults.silent || (faults.drop_p > 0 &&
                          std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < faults.drop_p)) {
      ++counters_.frames_lost;
      continue;
    }
    if (faults.bad_crc) out[k].data[0] ^= 0x5A;
    if (faulted) ++counters_.frames_faulted;
    ++counters_.frames_sent;
    out[kept++] = out[k];
  }
  return kept;
}

}  // namespace dodont::simbus
