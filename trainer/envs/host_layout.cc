// The robot-host view of an env, read off the MuJoCo model so it cannot drift from the MJCF.
#include "envs/host_layout.h"

#include <cmath>
#include <span>

#include "envs/observation.h"

namespace dodont::envs {
namespace {

std::string name_of(const mjModel* m, int type, int id) {
  const char* n = mj_id2name(m, type, id);
  return n ? n : std::to_string(id);
}

struct Builder {
  HostLayout* out;
  void add(const std::string& name, const char* unit) {
    out->observation.push_back(name);
    out->observation_unit.push_back(unit);
  }
  void add_vector(const std::string& name, int n, const char* unit) {
    for (int i = 0; i < n; ++i) add(name + ":" + std::to_string(i), unit);
  }
};

bool is_hinge(const mjModel* m, int j) {
  return m->jnt_type[j] == mjJNT_HINGE;
}

// Joints in qpos order with the given types (hinge / slide only: one qpos and one dof each).
std::vector<int> scalar_joints(const mjModel* m) {
  std::vector<int> js;
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_type[j] == mjJNT_HINGE || m->jnt_type[j] == mjJNT_SLIDE) js.push_back(j);
  }
  return js;
}

void add_joint_states(Builder& b, const mjModel* m, std::span<const int> joints) {
  for (int j : joints) b.add("q:" + name_of(m, mjOBJ_JOINT, j), is_hinge(m, j) ? "rad" : "m");
  for (int j : joints) b.add("qd:" + name_of(m, mjOBJ_JOINT, j), is_hinge(m, j) ? "rad/s" : "m/s");
}

std::string sensor_at(const mjModel* m, int adr) {
  for (int s = 0; s < m->nsensor; ++s) {
    if (m->sensor_adr[s] == adr) return name_of(m, mjOBJ_SENSOR, s);
  }
  throw EnvError("no sensor at sensordata address " + std::to_string(adr));
}

// The actuator's transmission target ("bthigh", or a tendon name) and its length unit.
std::string target_of(const mjModel* m, int a, bool* angular) {
  const int id = m->actuator_trnid[2 * a];
  if (m->actuator_trntype[a] == mjTRN_JOINT) {
    *angular = is_hinge(m, id);
    return name_of(m, mjOBJ_JOINT, id);
  }
  if (m->actuator_trntype[a] == mjTRN_TENDON) {
    *angular = false;
    return name_of(m, mjOBJ_TENDON, id);
  }
  throw EnvError("actuator " + name_of(m, mjOBJ_ACTUATOR, a) +
                 ": only joint and tendon transmissions have a host layout");
}

}  // namespace

HostLayout host_layout(const RobotModel& model) {
  const mjModel* m = model.mj();
  const RobotSpec& spec = model.spec();
  HostLayout h;
  Builder b{&h};
  const std::vector<int> joints = scalar_joints(m);
  switch (spec.robot) {
    case Robot::kCheetah:
    case Robot::kPointMass:
      add_joint_states(b, m, joints);  // qpos then qvel, every joint (root included)
      break;
    case Robot::kQuadruped: {
      const ModelIndex& ix = model.index();
      b.add_vector("xpos:" + name_of(m, mjOBJ_GEOM, ix.torso_geom), 3, "m");
      add_joint_states(b, m, joints);  // the 16 hinges after the free joint
      for (int a = 0; a < m->nu; ++a) {
        bool angular = false;
        target_of(m, a, &angular);
        b.add("act:" + name_of(m, mjOBJ_ACTUATOR, a), angular ? "rad" : "m");
      }
      b.add_vector("sensor:" + sensor_at(m, ix.velocimeter), 3, "m/s");
      b.add("upright:" + name_of(m, mjOBJ_BODY, ix.torso_body), "1");
      b.add_vector("sensor:" + sensor_at(m, ix.imu_accel), 3, "m/s^2");
      b.add_vector("sensor:" + sensor_at(m, ix.imu_gyro), 3, "rad/s");
      for (int t = 0; t < 4; ++t) {
        b.add_vector("asinh:sensor:" + sensor_at(m, ix.toe_force[t]), 3, "asinh(N)");
      }
      for (int t = 0; t < 4; ++t) {
        b.add_vector("asinh:sensor:" + sensor_at(m, ix.toe_torque[t]), 3, "asinh(N m)");
      }
      break;
    }
  }
  if (static_cast<int>(h.observation.size()) != spec.obs_dim) {
    throw EnvError(std::string(spec.name) + " host layout names " +
                   std::to_string(h.observation.size()) + " observation elements, the env has " +
                   std::to_string(spec.obs_dim));
  }

  // Actions: the env maps a in [-1, 1] to ctrl = centre + a * half range (env.cc).
  std::vector<bool> spanned(static_cast<size_t>(m->njnt),
                            false);       // servo: joints a transmission moves
  std::vector<std::vector<double>> rows;  // servo: transmission per actuator over all joints
  for (int a = 0; a < m->nu; ++a) {
    const std::string actuator = name_of(m, mjOBJ_ACTUATOR, a);
    bool angular = false;
    const std::string target = target_of(m, a, &angular);
    const double lo = m->actuator_ctrlrange[2 * a], hi = m->actuator_ctrlrange[2 * a + 1];
    const double centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    const double gain = m->actuator_gainprm[mjNGAIN * a];
    const double gear = m->actuator_gear[6 * a];
    std::string mode;
    double unit = 1;  // real units per ctrl unit
    if (m->actuator_biastype[a] == mjBIAS_NONE && m->actuator_gaintype[a] == mjGAIN_FIXED &&
        m->actuator_dyntype[a] == mjDYN_NONE) {
      mode = "torque";  // force = gain * ctrl, joint torque = gear * force
      unit = gain * gear;
    } else if (m->actuator_biastype[a] == mjBIAS_AFFINE && m->actuator_biasprm[mjNBIAS * a] == 0 &&
               std::fabs(m->actuator_biasprm[mjNBIAS * a + 1] + gain) <= 1e-9 * std::fabs(gain) &&
               m->actuator_gaintype[a] == mjGAIN_FIXED &&
               (m->actuator_dyntype[a] == mjDYN_NONE || m->actuator_dyntype[a] == mjDYN_FILTER)) {
      // force = kp (act - length): a position servo, computed by the host from joint feedback
      mode = "servo";
      std::vector<double> row(static_cast<size_t>(m->njnt), 0.0);
      const int id = m->actuator_trnid[2 * a];
      if (m->actuator_trntype[a] == mjTRN_JOINT) {
        row[static_cast<size_t>(id)] = gear;
      } else {
        for (int w = m->tendon_adr[id]; w < m->tendon_adr[id] + m->tendon_num[id]; ++w) {
          if (m->wrap_type[w] != mjWRAP_JOINT || !is_hinge(m, m->wrap_objid[w])) {
            throw EnvError("actuator " + actuator + ": tendon " + target +
                           " is not a fixed tendon of hinges");
          }
          row[static_cast<size_t>(m->wrap_objid[w])] += gear * m->wrap_prm[w];
        }
      }
      for (int j = 0; j < m->njnt; ++j) {
        if (row[static_cast<size_t>(j)] != 0) spanned[static_cast<size_t>(j)] = true;
      }
      rows.push_back(row);
      h.servo_kp.push_back(static_cast<float>(gain));
      h.servo_tau_s.push_back(m->actuator_dyntype[a] == mjDYN_FILTER
                                  ? static_cast<float>(m->actuator_dynprm[mjNDYN * a])
                                  : 0.0f);
    } else {
      throw EnvError("actuator " + actuator +
                     ": neither a motor nor a position servo (kp * (ctrl - length))");
    }
    if (h.action_mode.empty()) h.action_mode = mode;
    if (mode != h.action_mode) {
      throw EnvError("actuator " + actuator + " is a " + mode + " actuator, earlier ones are " +
                     h.action_mode + ": one action mode per robot");
    }
    h.action.push_back(mode == "servo" ? actuator : target);
    h.action_offset.push_back(static_cast<float>(centre * unit));
    h.action_scale.push_back(static_cast<float>(half * unit));
  }
  if (h.action_mode == "servo") {
    std::vector<int> cols;
    for (int j = 0; j < m->njnt; ++j) {
      if (!spanned[static_cast<size_t>(j)]) continue;
      cols.push_back(j);
      h.servo_joints.push_back(name_of(m, mjOBJ_JOINT, j));
    }
    for (const auto& row : rows) {
      for (int j : cols)
        h.servo_transmission.push_back(static_cast<float>(row[static_cast<size_t>(j)]));
    }
  }
  h.period_ns = std::llround(spec.env_step_seconds() * 1e9);
  return h;
}

}  // namespace dodont::envs
