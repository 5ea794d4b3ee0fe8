// The ROS-free control loop of dnnctl_node (see control_loop.hpp).
#include "control_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace dnnctl_node {

namespace {

constexpr size_t kStepTimes = 100000;  // 1000 s at 100 Hz: a whole test flight

void check(DnnctlStatus status, const std::string& what) {
  if (status != DNNCTL_STATUS_OK) throw std::runtime_error(what + ": " + last_error());
}

bool finite(const Vec3& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

const char* or_null(const std::string& s) { return s.empty() ? nullptr : s.c_str(); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = static_cast<size_t>(std::ceil(q * v.size())) - 1;
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

Mode parse_mode(const std::string& name) {
  if (name == "online") return Mode::Online;
  if (name == "frozen") return Mode::Frozen;
  if (name == "pid") return Mode::Pid;
  throw std::invalid_argument("mode `" + name + "`: expected online, frozen or pid");
}

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::Online: return "online";
    case Mode::Frozen: return "frozen";
    case Mode::Pid: return "pid";
  }
  return "?";
}

ControlLoop::ControlLoop(const Config& config) : config_(config), mode_(config.mode) {
  try {
    check(dnnctl_new(config.model_path.c_str(), or_null(config.settings_json), &online_),
          "model " + config.model_path);
    check(dnnctl_new(config.model_path.c_str(), "{\"mode\": \"frozen\"}", &frozen_),
          "model " + config.model_path);
    check(dnnctl_pid_new(or_null(config.vehicle_path), &pid_), "PID");
    check(dnnctl_velocity_new(config.velocity_window, &velocity_), "velocity_window");
    if (!config.trajectory_json.empty() && !config.reference_file.empty())
      throw std::runtime_error("give ~trajectory or ~reference_file, not both");
    if (!config.trajectory_json.empty())
      check(dnnctl_trajectory_new(config.trajectory_json.c_str(), &trajectory_), "trajectory");
    if (!config.reference_file.empty())
      check(dnnctl_trajectory_from_file(config.reference_file.c_str(), &trajectory_),
            "reference_file");
    check(dnnctl_preview_s(online_, &preview_s_), "settings");
    check(dnnctl_acceleration_window_s(online_, &window_s_), "settings");
    if (preview_s_ > 0 && !trajectory_)
      throw std::runtime_error(
          "the settings' learner reads the reference " + std::to_string(preview_s_) +
          " s ahead (\"learner\": \"ff\"), and a reference topic gives only the present: "
          "give ~trajectory or ~reference_file");
  } catch (...) {
    release();
    throw;
  }
}

ControlLoop::~ControlLoop() { release(); }

void ControlLoop::release() {
  dnnctl_free(online_);
  dnnctl_free(frozen_);
  dnnctl_pid_free(pid_);
  dnnctl_velocity_free(velocity_);
  dnnctl_trajectory_free(trajectory_);
  online_ = frozen_ = nullptr;
  pid_ = nullptr;
  velocity_ = nullptr;
  trajectory_ = nullptr;
}

bool ControlLoop::on_pose(const Pose& pose) {
  if (!std::isfinite(pose.t_s) || !finite(pose.position_m) || !std::isfinite(pose.yaw_rad) ||
      (pose.has_velocity && !finite(pose.velocity_m_s))) {
    counts_.non_finite_pose++;
    return false;
  }
  if (have_pose_ && pose.t_s <= pose_.t_s) {
    counts_.out_of_order_pose++;
    return false;
  }
  Vec3 v{};
  if (dnnctl_velocity_push(velocity_, pose.t_s, pose.position_m.data(), v.data()) !=
      DNNCTL_STATUS_OK) {
    counts_.out_of_order_pose++;
    return false;
  }
  estimated_velocity_m_s_ = v;
  pose_ = pose;
  have_pose_ = true;
  return true;
}

void ControlLoop::restart_history() {
  dnnctl_restart(online_);
  dnnctl_restart(frozen_);
}

StepResult ControlLoop::step(double now_s, double reference_t_s, const Reference* topic_ref) {
  auto clock = std::chrono::steady_clock::now();
  StepResult out;
  Reference ref;
  DnnctlReference ahead{};
  bool have_ref = topic_ref != nullptr;
  if (trajectory_) {
    DnnctlReference r;
    have_ref = dnnctl_trajectory_sample(trajectory_, reference_t_s, &r) == DNNCTL_STATUS_OK;
    const double ahead_t_s = reference_t_s + preview_s_;
    if (preview_s_ > 0)
      have_ref = have_ref &&
                 dnnctl_trajectory_sample(trajectory_, ahead_t_s, &ahead) == DNNCTL_STATUS_OK;
    if (preview_s_ > 0 && window_s_ > 0) {
      // The mean acceleration over the window, from the velocities at its ends.
      DnnctlReference early, late;
      have_ref = have_ref &&
                 dnnctl_trajectory_sample(trajectory_, ahead_t_s - window_s_ / 2, &early) ==
                     DNNCTL_STATUS_OK &&
                 dnnctl_trajectory_sample(trajectory_, ahead_t_s + window_s_ / 2, &late) ==
                     DNNCTL_STATUS_OK;
      for (int i = 0; i < 3; i++)
        ahead.acceleration_m_s2[i] = (late.velocity_m_s[i] - early.velocity_m_s[i]) / window_s_;
    }
    std::copy(r.position_m, r.position_m + 3, ref.position_m.begin());
    std::copy(r.velocity_m_s, r.velocity_m_s + 3, ref.velocity_m_s.begin());
  } else if (topic_ref) {
    ref = *topic_ref;
  }
  if (!have_pose_ || !have_ref) return out;  // Waiting: nothing is sent before a pose
  counts_.steps++;
  if (now_s - pose_.t_s > config_.pose_timeout_s) {
    // Stale pose: hover, learning paused (no controller step); the history and the
    // velocity estimate start again when poses return.
    counts_.stale_pose++;
    if (!stale_) {
      stale_ = true;
      dnnctl_velocity_clear(velocity_);
    }
    out.kind = StepKind::Hover;
  } else {
    if (stale_) {
      stale_ = false;
      restart_history();
    }
    const Vec3& v = pose_.has_velocity ? pose_.velocity_m_s : estimated_velocity_m_s_;
    out = step_controller(v, ref, ahead);
  }
  double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - clock).count();
  step_us_.push_back(us);
  if (step_us_.size() > kStepTimes) step_us_.pop_front();
  return out;
}

StepResult ControlLoop::step_controller(const Vec3& v, const Reference& ref,
                                        const DnnctlReference& ahead) {
  StepResult out;
  DnnctlStatus status;
  if (mode_ == Mode::Pid) {
    status = dnnctl_pid_step(pid_, pose_.position_m.data(), v.data(), pose_.yaw_rad,
                             ref.position_m.data(), ref.velocity_m_s.data(), out.command.data());
  } else if (mode_ == Mode::Online && preview_s_ > 0) {
    DnnctlStep s;
    status = dnnctl_step_ahead(online_, pose_.position_m.data(), v.data(), pose_.yaw_rad,
                               ref.position_m.data(), ref.velocity_m_s.data(),
                               ahead.velocity_m_s, ahead.acceleration_m_s2, &s);
    if (status == DNNCTL_STATUS_OK) std::copy(s.command, s.command + 3, out.command.begin());
  } else {
    DnnctlStep s;
    status = dnnctl_step(mode_ == Mode::Online ? online_ : frozen_, pose_.position_m.data(),
                         v.data(), pose_.yaw_rad, ref.position_m.data(), ref.velocity_m_s.data(),
                         nullptr, &s);
    if (status == DNNCTL_STATUS_OK) std::copy(s.command, s.command + 3, out.command.begin());
  }
  if (status != DNNCTL_STATUS_OK) {
    counts_.non_finite_step++;
    out.command = Vec3{};
    out.kind = StepKind::Fallback;
  } else {
    out.kind = StepKind::Controller;
  }
  return out;
}

void ControlLoop::set_mode(Mode mode) {
  if (mode == mode_) return;
  mode_ = mode;
  restart_history();
}

void ControlLoop::save_weights(const std::string& path) {
  check(dnnctl_save_weights(online_, path.c_str()), "saving the weights to " + path);
}

Diagnostics ControlLoop::diagnostics(double now_s) const {
  Diagnostics d;
  d.counts = counts_;
  dnnctl_events(online_, &d.counts.events);
  std::vector<double> times(step_us_.begin(), step_us_.end());
  d.step_p50_us = percentile(times, 0.50);
  d.step_p99_us = percentile(times, 0.99);
  d.pose_age_s = have_pose_ ? now_s - pose_.t_s : -1;
  d.mode = mode_;
  return d;
}

void ReplayPairs::push_pose(const Pose& pose) { poses_.emplace_back(pose.stamp_ns, pose); }

void ReplayPairs::push_reference(uint64_t stamp_ns, const Reference& reference) {
  references_[stamp_ns] = reference;
}

bool ReplayPairs::pop(Pose* pose, Reference* reference) {
  while (!poses_.empty()) {
    const uint64_t stamp = poses_.front().first;
    // References older than the oldest waiting pose can pair with nothing any more.
    while (!references_.empty() && references_.begin()->first < stamp) {
      references_.erase(references_.begin());
      unpaired_++;
    }
    auto it = references_.find(stamp);
    if (it != references_.end()) {
      *pose = poses_.front().second;
      *reference = it->second;
      poses_.pop_front();
      references_.erase(it);
      return true;
    }
    if (references_.empty()) return false;  // its reference may still come
    poses_.pop_front();  // a later reference came first: this stamp has none
    unpaired_++;
  }
  return false;
}

}  // namespace dnnctl_node
