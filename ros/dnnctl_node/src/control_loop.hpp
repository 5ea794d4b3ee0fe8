// The control loop of dnnctl_node without ROS: the latest pose, the velocity estimate, the
// reference, the controller of the selected mode (online DNN, frozen DNN0, PID) and the
// guards a flight needs (stale-pose watchdog, non-finite inputs), with their counts and the
// step times. ros1_node.cpp only moves messages in and out of it, so a ROS 2 port replaces
// that one file. Frames, units and signs as docs/controller.md states them (world frame,
// z up; commands {pitch rad, roll rad, climb m/s}).
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "dnnctl.h"
#include "last_error.hpp"

namespace dnnctl_node {

using Vec3 = std::array<double, 3>;

enum class Mode { Online, Frozen, Pid };

// Parses "online", "frozen" or "pid"; throws std::invalid_argument naming the value.
Mode parse_mode(const std::string& name);
const char* mode_name(Mode mode);

struct Config {
  std::string model_path;
  std::string settings_json;     // the ABI's settings (docs/controller.md), "" for defaults
  std::string trajectory_json;   // the reference as dnnctl_trajectory_new takes it, or ""
  std::string reference_file;    // or a reference CSV, as `dnnctl evaluate --reference` takes it
  std::string vehicle_path;      // for the PID's limits and rate; "" for the built-in
  Mode mode = Mode::Online;
  double pose_timeout_s = 0.1;   // watchdog: no pose for this long gives the hover command
  size_t velocity_window = 10;   // the simulator's and the paper's moving average
};

// One pose as the node received it: time (s), world position (m), yaw (rad); the velocity
// when the message carries one (Odometry), else the estimator's.
struct Pose {
  double t_s = 0;
  uint64_t stamp_ns = 0;  // the message's stamp as ROS gives it (replay pairs by it)
  Vec3 position_m{};
  double yaw_rad = 0;
  bool has_velocity = false;
  Vec3 velocity_m_s{};
};

struct Reference {
  Vec3 position_m{};
  Vec3 velocity_m_s{};
};

// What one control step sent and why.
enum class StepKind { Controller, Hover, Fallback, Waiting };

struct StepResult {
  StepKind kind = StepKind::Waiting;
  Vec3 command{};  // {pitch rad, roll rad, vertical velocity m/s}
};

struct Counts {
  uint64_t steps = 0;
  uint64_t stale_pose = 0;         // steps given the hover command by the watchdog
  uint64_t non_finite_pose = 0;    // poses refused (NaN or infinite)
  uint64_t non_finite_step = 0;    // steps whose inputs the controller refused: fallback sent
  uint64_t out_of_order_pose = 0;  // poses not after the last one, ignored
  DnnctlEvents events{};           // the controller's guards (nan_fallback, rollback, saturated)
};

struct Diagnostics {
  Counts counts;
  double step_p50_us = 0, step_p99_us = 0;
  double pose_age_s = -1;  // -1: no pose yet
  Mode mode = Mode::Online;
};

class ControlLoop {
 public:
  explicit ControlLoop(const Config& config);  // throws std::runtime_error with the ABI's message
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  // A pose arrived; returns false when it was refused (non-finite, or not after the last).
  bool on_pose(const Pose& pose);
  // One control step at time now_s; `reference_t_s` is the reference's clock (for a
  // trajectory) and `reference` the topic's latest (when there is no trajectory).
  StepResult step(double now_s, double reference_t_s, const Reference* reference);
  void set_mode(Mode mode);
  // Writes the online learner's weights as a model file; throws with the ABI's message.
  void save_weights(const std::string& path);
  Diagnostics diagnostics(double now_s) const;
  bool has_trajectory() const { return trajectory_ != nullptr; }

 private:
  StepResult step_controller(const Vec3& velocity_m_s, const Reference& ref,
                             const DnnctlReference& ahead);
  void restart_history();
  void release();

  Config config_;
  DnnctlController* online_ = nullptr;
  DnnctlController* frozen_ = nullptr;
  DnnctlPid* pid_ = nullptr;
  DnnctlVelocityEstimator* velocity_ = nullptr;
  DnnctlTrajectory* trajectory_ = nullptr;
  // How far ahead the online learner reads the reference, s (dnnctl_preview_s): 0 for the
  // paper's learner; the learner beyond the paper (settings "learner": "ff") steps by
  // dnnctl_step_ahead with the trajectory sampled that far ahead.
  double preview_s_ = 0;
  // The window the acceleration ahead is the mean over, s (0: sampled at the preview).
  double window_s_ = 0;
  Mode mode_;
  bool have_pose_ = false;
  bool stale_ = false;
  Pose pose_;
  Vec3 estimated_velocity_m_s_{};
  Counts counts_;
  std::deque<double> step_us_;  // the latest step times (at most kStepTimes)
};

// Replay mode (a bag played through the node): each pose message is one control step, with
// the reference message of the same stamp (ns), so that the step sees what shadow mode sees
// at that command time, whatever order the two topics' messages arrive in. A pose waits
// here until its reference has come; a pose whose stamp no reference has (a later one came
// first) is dropped and counted, as is a reference older than every waiting pose.
class ReplayPairs {
 public:
  void push_pose(const Pose& pose);
  void push_reference(uint64_t stamp_ns, const Reference& reference);
  // The oldest waiting pose whose reference has come, and that reference; false if none.
  bool pop(Pose* pose, Reference* reference);
  uint64_t unpaired() const { return unpaired_; }

 private:
  std::deque<std::pair<uint64_t, Pose>> poses_;
  std::map<uint64_t, Reference> references_;
  uint64_t unpaired_ = 0;
};

}  // namespace dnnctl_node
