// dnnctl_sim_node: dnnctl's simulator on a ROS 1 graph, so the whole loop runs over topics.
// It publishes the motion-capture samples (geometry_msgs/TransformStamped, as vicon_bridge
// does, at the vehicle's motion-capture rate in simulated time) and /clock, and takes
// geometry_msgs/Twist commands (bebop_autonomy's cmd_vel: linear.x pitch, linear.y roll,
// linear.z climb). The flight is the C library's (dnnctl_sim_*), the one `evaluate` flies.
//
// Lock-step in simulated time (use_sim_time): for each control step the samples taken up to
// it are published, then /clock at the step's time; the controller node's timer fires on
// that clock and its command is the step's. So a flight runs as fast as the two nodes
// exchange messages, and its numbers are evaluate's up to the message timing; a command that
// does not come within ~command_timeout_s (wall time) is counted and the last one held.
//
// Parameters (~): vehicle (file; "" built in), trajectory (JSON, as dnnctl_trajectory_new),
// duration_s (after the hover, 120), seed (1), pose_topic (/vicon/bebop/bebop), pose_type
// (TransformStamped, PoseStamped, or Odometry: nav_msgs/Odometry whose twist is the world-frame
// velocity the simulator's estimator gives on the samples, `child_frame_id` empty; its window
// velocity_window, 10), command_topic
// (/bebop/cmd_vel), start_time (clock at t = 0, 1000 s), command_timeout_s (1),
// connect_timeout_s (wall time to wait for a controller on the graph before giving up, 60 s;
// 0 waits for ever), result (a
// JSON file written at the end: MAE, steps, missed commands, wall time), pose_gap_from_s and
// pose_gap_to_s (no poses published in that span of flight time, for the watchdog test),
// nan_pose_at_s (a NaN pose published at that time, for the guard test), commands_csv (a
// file: every step's time and the command it got).
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <limits>
#include <mutex>

#include "dnnctl.h"
#include "last_error.hpp"

namespace {

using dnnctl_node::last_error;

geometry_msgs::Quaternion quaternion(const double e[3]) {  // ZYX: yaw, pitch, roll
  double cr = std::cos(e[0] / 2), sr = std::sin(e[0] / 2);
  double cp = std::cos(e[1] / 2), sp = std::sin(e[1] / 2);
  double cy = std::cos(e[2] / 2), sy = std::sin(e[2] / 2);
  geometry_msgs::Quaternion q;
  q.w = cr * cp * cy + sr * sp * sy;
  q.x = sr * cp * cy - cr * sp * sy;
  q.y = cr * sp * cy + sr * cp * sy;
  q.z = cr * cp * sy - sr * sp * cy;
  return q;
}

struct Commands {
  std::mutex m;
  std::condition_variable cv;
  uint64_t received = 0;
  double last[3] = {0, 0, 0};
  void on(const geometry_msgs::Twist& t) {
    std::lock_guard<std::mutex> g(m);
    last[0] = t.linear.x;
    last[1] = t.linear.y;
    last[2] = t.linear.z;
    received++;
    cv.notify_all();
  }
};

enum class PoseType { TransformStamped, PoseStamped, Odometry };

PoseType parse_pose_type(const std::string& name) {
  if (name == "TransformStamped") return PoseType::TransformStamped;
  if (name == "PoseStamped") return PoseType::PoseStamped;
  if (name == "Odometry") return PoseType::Odometry;
  throw std::runtime_error("parameter ~pose_type `" + name +
                           "`: expected TransformStamped, PoseStamped or Odometry");
}

struct Options {
  double start_time = 1000, timeout_s = 1, connect_timeout_s = 60, gap_from = -1, gap_to = -1,
         nan_at = -1;
  std::string result, commands_csv;
};

class SimNode {
 public:
  SimNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    std::string vehicle, trajectory, pose_topic, command_topic;
    pnh.param<std::string>("vehicle", vehicle, "");
    if (!pnh.getParam("trajectory", trajectory))
      throw std::runtime_error("parameter ~trajectory (JSON) is required");
    double duration_s;
    int seed;
    pnh.param("duration_s", duration_s, 120.0);
    pnh.param("seed", seed, 1);
    pnh.param<std::string>("pose_topic", pose_topic, "/vicon/bebop/bebop");
    pnh.param<std::string>("command_topic", command_topic, "/bebop/cmd_vel");
    pnh.param("start_time", o_.start_time, 1000.0);
    pnh.param("command_timeout_s", o_.timeout_s, 1.0);
    pnh.param("connect_timeout_s", o_.connect_timeout_s, 60.0);
    if (!(o_.connect_timeout_s >= 0))
      throw std::runtime_error("parameter ~connect_timeout_s: expected 0 (no limit) or more seconds");
    pnh.param<std::string>("result", o_.result, "");
    pnh.param("pose_gap_from_s", o_.gap_from, -1.0);
    pnh.param("pose_gap_to_s", o_.gap_to, -1.0);
    pnh.param("nan_pose_at_s", o_.nan_at, -1.0);
    pnh.param<std::string>("commands_csv", o_.commands_csv, "");
    if (!o_.commands_csv.empty()) {
      csv_.open(o_.commands_csv);
      csv_.precision(17);
      csv_ << "t_s,pitch_rad,roll_rad,vz_m_s,received\n";
    }
    if (dnnctl_sim_new(vehicle.empty() ? nullptr : vehicle.c_str(), trajectory.c_str(),
                       duration_s, static_cast<uint64_t>(seed), &sim_) != DNNCTL_STATUS_OK)
      throw std::runtime_error(last_error());
    std::string pose_type;
    pnh.param<std::string>("pose_type", pose_type, "TransformStamped");
    pose_type_ = parse_pose_type(pose_type);
    if (pose_type_ == PoseType::Odometry) {
      int window;
      pnh.param("velocity_window", window, 10);
      if (window < 1 || dnnctl_velocity_new(static_cast<size_t>(window), &velocity_) != DNNCTL_STATUS_OK)
        throw std::runtime_error("parameter ~velocity_window: expected at least 1");
    }
    switch (pose_type_) {
      case PoseType::PoseStamped:
        pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>(pose_topic, 1000);
        break;
      case PoseType::Odometry:
        pose_pub_ = nh.advertise<nav_msgs::Odometry>(pose_topic, 1000);
        break;
      case PoseType::TransformStamped:
        pose_pub_ = nh.advertise<geometry_msgs::TransformStamped>(pose_topic, 1000);
        break;
    }
    clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    cmd_sub_ = nh.subscribe(command_topic, 100, &Commands::on, &commands_,
                            ros::TransportHints().tcpNoDelay());
  }
  ~SimNode() {
    dnnctl_sim_free(sim_);
    dnnctl_velocity_free(velocity_);
  }

  int run() {
    if (!wait_for_controller()) {
      ROS_FATAL("dnnctl_sim_node: no controller on the graph after %.0f s (wall): nothing "
                "subscribed to %s or published on %s; is dnnctl_node running (see its log)?",
                o_.connect_timeout_s, pose_pub_.getTopic().c_str(), cmd_sub_.getTopic().c_str());
      return 1;
    }
    auto wall = std::chrono::steady_clock::now();
    uint64_t steps = 0, missed = 0, consecutive_missed = 0;
    DnnctlSimState st;
    dnnctl_sim_state(sim_, &st);
    while (ros::ok() && st.running) {
      publish_samples(st.mocap_samples);
      uint64_t before = received();
      publish_clock(st.t_s);
      double u[3];
      bool got = wait_command(before, u);
      if (!got) missed++;
      consecutive_missed = got ? 0 : consecutive_missed + 1;
      if (o_.connect_timeout_s > 0 && consecutive_missed * o_.timeout_s >= o_.connect_timeout_s) {
        ROS_FATAL("dnnctl_sim_node: no command on %s for %lu steps in a row (%.0f s wall) at "
                  "t = %.2f s: the controller is gone",
                  cmd_sub_.getTopic().c_str(), static_cast<unsigned long>(consecutive_missed),
                  consecutive_missed * o_.timeout_s, st.t_s);
        write_result(std::numeric_limits<double>::quiet_NaN(), steps, missed, 0.0,
                     "controller lost");
        return 1;
      }
      if (csv_.is_open())
        csv_ << st.t_s << ',' << u[0] << ',' << u[1] << ',' << u[2] << ',' << got << '\n';
      if (dnnctl_sim_step(sim_, u, 0.0) != DNNCTL_STATUS_OK) {
        ROS_ERROR("dnnctl_sim_node: %s", last_error().c_str());
        return 1;
      }
      steps++;
      dnnctl_sim_state(sim_, &st);
    }
    double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
    double mae = std::numeric_limits<double>::quiet_NaN();
    std::string stop = "finished";
    if (dnnctl_sim_mae(sim_, &mae) != DNNCTL_STATUS_OK) stop = last_error();
    write_result(mae, steps, missed, wall_s, stop);
    ROS_INFO("dnnctl_sim_node: %lu steps, MAE %.6f m, %lu commands missed, %.1f s wall",
             static_cast<unsigned long>(steps), mae, static_cast<unsigned long>(missed), wall_s);
    return 0;
  }

 private:
  uint64_t received() {
    std::lock_guard<std::mutex> g(commands_.m);
    return commands_.received;
  }

  bool wait_command(uint64_t before, double u[3]) {
    std::unique_lock<std::mutex> g(commands_.m);
    bool got = commands_.cv.wait_for(g, std::chrono::duration<double>(o_.timeout_s),
                                     [&] { return commands_.received > before; });
    for (int i = 0; i < 3; i++) u[i] = std::isfinite(commands_.last[i]) ? commands_.last[i] : 0;
    return got;
  }

  // The controller node waits for a valid clock before it subscribes to the poses: the
  // clock stands 0.5 s before the flight until it has subscribed and advertised its
  // command, then runs to the flight in control periods (its timer, made on that clock, has
  // its phase on the flight's control steps).
  // False when no controller came within ~connect_timeout_s.
  bool wait_for_controller() {
    ros::WallRate r(100);
    const auto since = std::chrono::steady_clock::now();
    while (ros::ok() && (pose_pub_.getNumSubscribers() == 0 || cmd_sub_.getNumPublishers() == 0)) {
      const double waited_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
      if (o_.connect_timeout_s > 0 && waited_s > o_.connect_timeout_s) return false;
      publish_clock(-0.5);
      r.sleep();
    }
    for (int k = -49; k < 0 && ros::ok(); k++) {
      publish_clock(k * 0.01);
      ros::WallDuration(0.004).sleep();
    }
    return true;
  }

  void publish_clock(double t_s) {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(o_.start_time + t_s);
    clock_pub_.publish(c);
  }

  void publish_samples(size_t available) {
    for (; published_ < available; published_++) {
      DnnctlMocapSample s;
      dnnctl_sim_mocap(sim_, published_, &s);
      if (s.t_s >= o_.gap_from && s.t_s < o_.gap_to) continue;
      // The estimate on the sample as measured (a NaN sample changes nothing in it).
      if (velocity_) dnnctl_velocity_push(velocity_, s.t_s, s.position_m, velocity_m_s_);
      geometry_msgs::TransformStamped m;
      m.header.stamp = ros::Time(o_.start_time + s.t_s);
      m.header.frame_id = "world";
      m.child_frame_id = "bebop";
      m.transform.translation.x = s.position_m[0];
      m.transform.translation.y = s.position_m[1];
      m.transform.translation.z = s.position_m[2];
      m.transform.rotation = quaternion(s.euler_rad);
      if (o_.nan_at >= 0 && !nan_sent_ && s.t_s >= o_.nan_at) {
        m.transform.translation.x = std::numeric_limits<double>::quiet_NaN();
        nan_sent_ = true;
      }
      switch (pose_type_) {
        case PoseType::PoseStamped: pose_pub_.publish(as_pose_stamped(m)); break;
        case PoseType::Odometry: pose_pub_.publish(as_odometry(m, velocity_m_s_)); break;
        case PoseType::TransformStamped: pose_pub_.publish(m); break;
      }
    }
  }

  // Odometry as a motion-capture odometry gives it: the pose, and the velocity in the world
  // frame (`child_frame_id` empty: the twist is in the header's frame).
  static nav_msgs::Odometry as_odometry(const geometry_msgs::TransformStamped& t,
                                        const double velocity_m_s[3]) {
    nav_msgs::Odometry o;
    o.header = t.header;
    o.pose.pose.position.x = t.transform.translation.x;
    o.pose.pose.position.y = t.transform.translation.y;
    o.pose.pose.position.z = t.transform.translation.z;
    o.pose.pose.orientation = t.transform.rotation;
    o.twist.twist.linear.x = velocity_m_s[0];
    o.twist.twist.linear.y = velocity_m_s[1];
    o.twist.twist.linear.z = velocity_m_s[2];
    return o;
  }

  static geometry_msgs::PoseStamped as_pose_stamped(const geometry_msgs::TransformStamped& t) {
    geometry_msgs::PoseStamped p;
    p.header = t.header;
    p.pose.position.x = t.transform.translation.x;
    p.pose.position.y = t.transform.translation.y;
    p.pose.position.z = t.transform.translation.z;
    p.pose.orientation = t.transform.rotation;
    return p;
  }

  void write_result(double mae, uint64_t steps, uint64_t missed, double wall_s,
                    const std::string& stop) {
    if (o_.result.empty()) return;
    std::string tmp = o_.result + ".tmp";
    {
      std::ofstream f(tmp);
      f.precision(17);
      f << "{\"mae_m\": ";
      if (std::isfinite(mae))
        f << mae;
      else
        f << "null";
      f << ", \"steps\": " << steps << ", \"missed_commands\": " << missed
        << ", \"wall_s\": " << wall_s << ", \"stop\": \"" << stop << "\"}\n";
    }
    std::rename(tmp.c_str(), o_.result.c_str());
  }

  DnnctlSim* sim_ = nullptr;
  Options o_;
  Commands commands_;
  size_t published_ = 0;
  bool nan_sent_ = false;
  PoseType pose_type_ = PoseType::TransformStamped;
  DnnctlVelocityEstimator* velocity_ = nullptr;  // Odometry's twist
  double velocity_m_s_[3] = {0, 0, 0};
  std::ofstream csv_;
  ros::Publisher pose_pub_, clock_pub_;
  ros::Subscriber cmd_sub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "dnnctl_sim_node");
  ros::NodeHandle nh, pnh("~");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  try {
    SimNode node(nh, pnh);
    int rc = node.run();
    ros::shutdown();
    return rc;
  } catch (const std::exception& e) {
    ROS_FATAL("dnnctl_sim_node: %s", e.what());
    return 1;
  }
}
