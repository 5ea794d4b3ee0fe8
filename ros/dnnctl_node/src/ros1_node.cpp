// dnnctl_node: the learned controller of dnnctl on a ROS 1 graph (roscpp). The ROS-specific
// part, and only it: parameters, topics, the timer, the service, the diagnostics. Every rule
// is in control_loop.cpp and the C library, so a ROS 2 port replaces this file alone.
//
// Parameters (private, ~): model (file), settings (the ABI's settings JSON), vehicle (file,
// for the PID), mode (online | frozen | pid), pose_topic, pose_type (PoseStamped |
// TransformStamped | Odometry), trajectory (JSON as dnnctl_trajectory_new takes it),
// reference_file (a CSV as `dnnctl evaluate --reference` takes it) or reference_topic (nav_msgs/Odometry: pose and twist of the reference), start_time (ROS time
// of the trajectory's t = 0; default: the first step), command_topic (/bebop/cmd_vel),
// control_rate_hz (the model's: 100), pose_timeout_s (0.1), velocity_window (10),
// save_on_shutdown (a file; "" for none), diagnostics_file (the last diagnostics as JSON,
// written at shutdown; "" for none), replay (false; true: no timer, one step on each pose
// message with the reference of its stamp, for a bag played through the node).
// Topics: ~mode (std_msgs/String in: online, frozen, pid), /diagnostics (out, 1 Hz).
// Service: ~save_weights (std_srvs/Trigger: writes ~save_path, default learned.json).
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "control_loop.hpp"

namespace dnnctl_node {
namespace {

double yaw_of(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

Pose pose_of(const ros::Time& stamp, double x, double y, double z,
             const geometry_msgs::Quaternion& q) {
  Pose p;
  p.t_s = stamp.toSec();
  p.stamp_ns = stamp.toNSec();
  p.position_m = {x, y, z};
  p.yaw_rad = yaw_of(q);
  return p;
}

class Ros1Node {
 public:
  Ros1Node(ros::NodeHandle& nh, ros::NodeHandle& pnh) : nh_(nh), pnh_(pnh) {
    Config c;
    if (!pnh.getParam("model", c.model_path))
      throw std::runtime_error("parameter ~model (the model file) is required");
    pnh.param<std::string>("settings", c.settings_json, "");
    pnh.param<std::string>("vehicle", c.vehicle_path, "");
    pnh.param<std::string>("trajectory", c.trajectory_json, "");
    pnh.param<std::string>("reference_file", c.reference_file, "");
    std::string mode;
    pnh.param<std::string>("mode", mode, "online");
    c.mode = parse_mode(mode);
    pnh.param("pose_timeout_s", c.pose_timeout_s, 0.1);
    int window;
    pnh.param("velocity_window", window, 10);
    if (window < 1) throw std::runtime_error("parameter ~velocity_window: expected at least 1");
    c.velocity_window = static_cast<size_t>(window);
    loop_ = std::make_unique<ControlLoop>(c);

    double start;
    if (pnh.getParam("start_time", start)) start_ = ros::Time(start);
    pnh.param<std::string>("save_on_shutdown", save_on_shutdown_, "");
    pnh.param<std::string>("save_path", save_path_, "learned.json");
    pnh.param<std::string>("diagnostics_file", diagnostics_file_, "");
    pnh.param("replay", replay_, false);
    // Replay: no message may be dropped (a queue without a limit, 0), and the commands go
    // out as fast as the bag plays.
    queue_ = replay_ ? 0 : 100;
    subscribe_pose();
    std::string reference_topic;
    pnh.param<std::string>("reference_topic", reference_topic, "");
    if (!loop_->has_trajectory()) {
      if (reference_topic.empty())
        throw std::runtime_error(
            "give ~trajectory (JSON), ~reference_file (CSV) or ~reference_topic (nav_msgs/Odometry)");
      reference_sub_ = nh.subscribe(reference_topic, replay_ ? 0 : 10, &Ros1Node::on_reference,
                                    this, ros::TransportHints().tcpNoDelay());
    }
    std::string command_topic;
    pnh.param<std::string>("command_topic", command_topic, "/bebop/cmd_vel");
    command_pub_ = nh.advertise<geometry_msgs::Twist>(command_topic, replay_ ? 10000 : 10);
    diagnostics_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
    mode_sub_ = pnh.subscribe("mode", 10, &Ros1Node::on_mode, this);
    save_srv_ = pnh.advertiseService("save_weights", &Ros1Node::on_save, this);
    double rate_hz;
    pnh.param("control_rate_hz", rate_hz, 100.0);
    if (!(rate_hz > 0 && rate_hz <= 1000))
      throw std::runtime_error("parameter ~control_rate_hz: expected (0, 1000] Hz");
    if (!replay_) timer_ = nh.createTimer(ros::Duration(1.0 / rate_hz), &Ros1Node::on_timer, this);
    diag_timer_ = nh.createWallTimer(ros::WallDuration(1.0), &Ros1Node::on_diagnostics, this);
  }

  ~Ros1Node() {
    if (!diagnostics_file_.empty()) write_diagnostics_file();
    if (!save_on_shutdown_.empty()) {
      try {
        loop_->save_weights(save_on_shutdown_);
        ROS_INFO("dnnctl_node: weights saved to %s", save_on_shutdown_.c_str());
      } catch (const std::exception& e) {
        ROS_ERROR("dnnctl_node: %s", e.what());
      }
    }
  }

 private:
  void subscribe_pose() {
    std::string topic, type;
    pnh_.param<std::string>("pose_topic", topic, "/vicon/bebop/bebop");
    pnh_.param<std::string>("pose_type", type, "TransformStamped");
    auto hints = ros::TransportHints().tcpNoDelay();
    if (type == "PoseStamped") {
      pose_sub_ = nh_.subscribe(topic, queue_, &Ros1Node::on_pose_stamped, this, hints);
    } else if (type == "TransformStamped") {
      pose_sub_ = nh_.subscribe(topic, queue_, &Ros1Node::on_transform, this, hints);
    } else if (type == "Odometry") {
      pose_sub_ = nh_.subscribe(topic, queue_, &Ros1Node::on_odometry, this, hints);
    } else {
      throw std::runtime_error("parameter ~pose_type `" + type +
                               "`: expected PoseStamped, TransformStamped or Odometry");
    }
  }

  void take(const Pose& p) {
    if (replay_ && loop_->has_trajectory()) return replay_step(p, nullptr);
    if (replay_) {
      replay_pairs_.push_pose(p);
      replay_steps();
      return;
    }
    if (!loop_->on_pose(p)) warn_refused();
  }
  static void warn_refused() {
    ROS_WARN_THROTTLE(1.0, "dnnctl_node: pose refused (non-finite or out of order)");
  }
  void on_pose_stamped(const geometry_msgs::PoseStamped& m) {
    const auto& q = m.pose.position;
    take(pose_of(m.header.stamp, q.x, q.y, q.z, m.pose.orientation));
  }
  void on_transform(const geometry_msgs::TransformStamped& m) {
    const auto& t = m.transform.translation;
    take(pose_of(m.header.stamp, t.x, t.y, t.z, m.transform.rotation));
  }
  void on_odometry(const nav_msgs::Odometry& m) {
    // The twist of a nav_msgs/Odometry is in the child frame; here it is taken as the
    // world-frame velocity, as a motion-capture odometry (child frame aligned) gives it.
    const auto& q = m.pose.pose.position;
    Pose p = pose_of(m.header.stamp, q.x, q.y, q.z, m.pose.pose.orientation);
    p.has_velocity = true;
    p.velocity_m_s = {m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z};
    take(p);
  }
  void on_reference(const nav_msgs::Odometry& m) {
    const auto& p = m.pose.pose.position;
    const auto& v = m.twist.twist.linear;
    reference_.position_m = {p.x, p.y, p.z};
    reference_.velocity_m_s = {v.x, v.y, v.z};
    have_reference_ = true;
    if (replay_) {
      replay_pairs_.push_reference(m.header.stamp.toNSec(), reference_);
      replay_steps();
    }
  }
  void on_mode(const std_msgs::String& m) {
    try {
      loop_->set_mode(parse_mode(m.data));
      ROS_INFO("dnnctl_node: mode %s", m.data.c_str());
    } catch (const std::exception& e) {
      ROS_ERROR("dnnctl_node: ~mode: %s", e.what());
    }
  }
  bool on_save(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    try {
      loop_->save_weights(save_path_);
      res.success = true;
      res.message = save_path_;
    } catch (const std::exception& e) {
      res.success = false;
      res.message = e.what();
    }
    return true;
  }

  // Replay: one step per pose, at its stamp, with the reference of that stamp (the
  // trajectory's, or the reference topic's message of the same stamp once it has come).
  void replay_steps() {
    Pose p;
    Reference ref;
    while (replay_pairs_.pop(&p, &ref)) replay_step(p, &ref);
  }
  void replay_step(const Pose& p, const Reference* ref) {
    if (!loop_->on_pose(p)) {
      warn_refused();
      return;
    }
    ros::Time stamp;
    stamp.fromNSec(p.stamp_ns);
    if (start_.isZero()) start_ = stamp;
    publish(loop_->step(p.t_s, (stamp - start_).toSec(), ref));
  }

  void on_timer(const ros::TimerEvent&) {
    ros::Time now = ros::Time::now();
    if (start_.isZero()) start_ = now;
    publish(loop_->step(now.toSec(), (now - start_).toSec(),
                        have_reference_ ? &reference_ : nullptr));
  }

  void publish(const StepResult& r) {
    if (r.kind == StepKind::Waiting) return;
    geometry_msgs::Twist cmd;  // bebop_autonomy: linear.x pitch, linear.y roll, linear.z climb
    cmd.linear.x = r.command[0];
    cmd.linear.y = r.command[1];
    cmd.linear.z = r.command[2];
    command_pub_.publish(cmd);
  }

  void write_diagnostics_file() {
    Diagnostics d = loop_->diagnostics(ros::Time::now().toSec());
    std::ofstream f(diagnostics_file_ + ".tmp");
    f.precision(17);
    f << "{\"steps\": " << d.counts.steps << ", \"stale_pose\": " << d.counts.stale_pose
      << ", \"non_finite_pose\": " << d.counts.non_finite_pose
      << ", \"non_finite_step\": " << d.counts.non_finite_step
      << ", \"out_of_order_pose\": " << d.counts.out_of_order_pose
      << ", \"nan_fallback\": " << d.counts.events.nan_fallback
      << ", \"rollback\": " << d.counts.events.rollback
      << ", \"saturated\": " << d.counts.events.saturated
      << ", \"step_p50_us\": " << d.step_p50_us << ", \"step_p99_us\": " << d.step_p99_us
      << ", \"replay_unpaired\": " << replay_pairs_.unpaired() << ", \"mode\": \""
      << mode_name(d.mode) << "\"}\n";
    f.close();
    std::rename((diagnostics_file_ + ".tmp").c_str(), diagnostics_file_.c_str());
  }

  void on_diagnostics(const ros::WallTimerEvent&) {
    Diagnostics d = loop_->diagnostics(ros::Time::now().toSec());
    diagnostic_msgs::DiagnosticStatus s;
    s.name = "dnnctl_node";
    s.hardware_id = "dnnctl";
    s.level = d.counts.stale_pose > last_stale_ ? diagnostic_msgs::DiagnosticStatus::WARN
                                                : diagnostic_msgs::DiagnosticStatus::OK;
    last_stale_ = d.counts.stale_pose;
    s.message = mode_name(d.mode);
    auto kv = [&s](const std::string& k, double v) {
      diagnostic_msgs::KeyValue p;
      p.key = k;
      std::ostringstream o;
      o.precision(17);
      o << v;
      p.value = o.str();
      s.values.push_back(p);
    };
    kv("steps", d.counts.steps);
    kv("stale_pose", d.counts.stale_pose);
    kv("non_finite_pose", d.counts.non_finite_pose);
    kv("non_finite_step", d.counts.non_finite_step);
    kv("out_of_order_pose", d.counts.out_of_order_pose);
    kv("nan_fallback", d.counts.events.nan_fallback);
    kv("rollback", d.counts.events.rollback);
    kv("saturated", d.counts.events.saturated);
    kv("step_p50_us", d.step_p50_us);
    kv("step_p99_us", d.step_p99_us);
    kv("pose_age_s", d.pose_age_s);
    diagnostic_msgs::DiagnosticArray a;
    a.header.stamp = ros::Time::now();
    a.status.push_back(s);
    diagnostics_pub_.publish(a);
  }

  ros::NodeHandle& nh_;
  ros::NodeHandle& pnh_;
  std::unique_ptr<ControlLoop> loop_;
  ros::Time start_;
  std::string save_on_shutdown_, save_path_, diagnostics_file_;
  Reference reference_;
  bool have_reference_ = false;
  bool replay_ = false;
  uint32_t queue_ = 100;  // the pose subscriber's queue; 0 (no limit) in replay
  ReplayPairs replay_pairs_;
  uint64_t last_stale_ = 0;
  ros::Subscriber pose_sub_, reference_sub_, mode_sub_;
  ros::Publisher command_pub_, diagnostics_pub_;
  ros::ServiceServer save_srv_;
  ros::Timer timer_;
  ros::WallTimer diag_timer_;
};

}  // namespace
}  // namespace dnnctl_node

int main(int argc, char** argv) {
  ros::init(argc, argv, "dnnctl_node");
  ros::NodeHandle nh, pnh("~");
  try {
    // The timer needs a valid clock; replay steps on the stamps, and `rosbag play --clock`
    // starts its clock only once the node has subscribed.
    bool replay = false;
    pnh.param("replay", replay, false);
    if (ros::Time::isSimTime() && !replay) ros::Time::waitForValid();
    dnnctl_node::Ros1Node node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("dnnctl_node: %s", e.what());
    return 1;
  }
  return 0;
}
