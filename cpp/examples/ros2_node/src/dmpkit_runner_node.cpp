// Example ROS 2 node: step a dmpkit model file with the header-only C++ runner and stream it.
//
//   ros2 run dmpkit_ros2_example dmpkit_runner --ros-args -p model_file:=/path/model.json
//       -p rate_hz:=500.0     (one command line)
//
// Joint models (DiscreteDMP, RhythmicDMP) publish sensor_msgs/JointState on ~/desired (names
// from the file's dof_names; position, velocity, and the acceleration in `effort`). Pose models
// (CartesianDMP, PeriodicCartesianDMP) publish geometry_msgs/PoseStamped on ~/desired_pose and
// geometry_msgs/TwistStamped on ~/desired_twist. A std_msgs/Float64MultiArray on ~/goal moves
// the goal (a discrete model's D values; a pose model's 3 position + 4 quaternion values (w, x,
// y, z)) or a rhythmic model's baseline. With alpha_phase_stop > 0, the measured joint_states
// (matched by name) slow the phase of a discrete movement (phase stopping, Ijspeert et al. 2013).
//
// Every buffer, the runners' and the messages', is allocated before the timer starts; a tick
// steps the runner (no allocation) and fills the preallocated message. Publishing goes through
// the ROS middleware, which may allocate: for a hard real-time loop, step the runner in the
// controller's own update (e.g. a ros2_control controller) and use realtime_tools' publishers.
#include <chrono>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dmpkit/dmpkit.hpp"
#include "geometry_msgs/msg/pose_stamped.hpp"
#include "geometry_msgs/msg/twist_stamped.hpp"
#include "rclcpp/rclcpp.hpp"
#include "sensor_msgs/msg/joint_state.hpp"
#include "std_msgs/msg/float64_multi_array.hpp"

class DmpkitRunnerNode : public rclcpp::Node {
 public:
  DmpkitRunnerNode() : rclcpp::Node("dmpkit_runner") {
    const std::string path = declare_parameter<std::string>("model_file", "");
    const double rate = declare_parameter<double>("rate_hz", 500.0);
    frame_id_ = declare_parameter<std::string>("frame_id", "world");
    alpha_phase_stop_ = declare_parameter<double>("alpha_phase_stop", 0.0);
    const bool filter = declare_parameter<bool>("filter_changes", true);
    if (path.empty()) throw std::runtime_error("set the parameter model_file");
    if (!(rate > 0.0)) throw std::runtime_error("rate_hz must be > 0");
    file_ = dmpkit::load_model(path);  // throws dmpkit::FileFormatError naming the problem
    nominal_dt_ = 1.0 / rate;

    const std::string& type = file_.model_type;
    if (type == "DiscreteDMP") {
      dmpkit::DiscreteOptions options;
      options.filter_changes = filter;
      discrete_.emplace(file_.discrete, options);
      start_joint_publisher(file_.discrete.dof_names);
      measured_.assign(file_.discrete.n_dof, 0.0);
      if (alpha_phase_stop_ > 0.0) {
        joint_sub_ = create_subscription<sensor_msgs::msg::JointState>(
            "joint_states", rclcpp::SensorDataQoS(),
            [this](const sensor_msgs::msg::JointState& msg) { on_joint_states(msg); });
      }
    } else if (type == "RhythmicDMP") {
      dmpkit::RhythmicOptions options;
      options.filter_changes = filter;
      rhythmic_.emplace(file_.rhythmic, options);
      start_joint_publisher(file_.rhythmic.dof_names);
    } else if (type == "CartesianDMP") {
      dmpkit::CartesianOptions options;
      options.filter_changes = filter && !file_.cartesian.similarity;
      cartesian_.emplace(file_.cartesian, options);
      start_pose_publishers();
    } else {
      periodic_.emplace(file_.periodic);
      start_pose_publishers();
    }
    goal_sub_ = create_subscription<std_msgs::msg::Float64MultiArray>(
        "~/goal", 10, [this](const std_msgs::msg::Float64MultiArray& msg) { on_goal(msg); });
    last_ = std::chrono::steady_clock::now();
    timer_ = create_wall_timer(std::chrono::duration<double>(nominal_dt_), [this] { tick(); });
    RCLCPP_INFO(get_logger(), "stepping %s from %s at %.1f Hz", type.c_str(), path.c_str(), rate);
  }

 private:
  dmpkit::ModelFile file_;
  std::optional<dmpkit::DiscreteRunner> discrete_;
  std::optional<dmpkit::RhythmicRunner> rhythmic_;
  std::optional<dmpkit::CartesianRunner> cartesian_;
  std::optional<dmpkit::PeriodicCartesianRunner> periodic_;
  std::string frame_id_;
  double nominal_dt_ = 0.002, alpha_phase_stop_ = 0.0;
  bool have_measured_ = false;
  std::vector<double> measured_;
  std::chrono::steady_clock::time_point last_;
  sensor_msgs::msg::JointState joint_msg_;
  geometry_msgs::msg::PoseStamped pose_msg_;
  geometry_msgs::msg::TwistStamped twist_msg_;
  rclcpp::Publisher<sensor_msgs::msg::JointState>::SharedPtr joint_pub_;
  rclcpp::Publisher<geometry_msgs::msg::PoseStamped>::SharedPtr pose_pub_;
  rclcpp::Publisher<geometry_msgs::msg::TwistStamped>::SharedPtr twist_pub_;
  rclcpp::Subscription<sensor_msgs::msg::JointState>::SharedPtr joint_sub_;
  rclcpp::Subscription<std_msgs::msg::Float64MultiArray>::SharedPtr goal_sub_;
  rclcpp::TimerBase::SharedPtr timer_;

  void start_joint_publisher(const std::vector<std::string>& names) {
    joint_msg_.name = names;
    joint_msg_.position.assign(names.size(), 0.0);
    joint_msg_.velocity.assign(names.size(), 0.0);
    joint_msg_.effort.assign(names.size(), 0.0);  // carries the desired acceleration
    joint_pub_ = create_publisher<sensor_msgs::msg::JointState>("~/desired", 10);
  }

  void start_pose_publishers() {
    pose_msg_.header.frame_id = frame_id_;
    twist_msg_.header.frame_id = frame_id_;
    pose_pub_ = create_publisher<geometry_msgs::msg::PoseStamped>("~/desired_pose", 10);
    twist_pub_ = create_publisher<geometry_msgs::msg::TwistStamped>("~/desired_twist", 10);
  }

  // The measured positions of the model's DOF, matched by joint name (no allocation).
  void on_joint_states(const sensor_msgs::msg::JointState& msg) {
    const auto& names = file_.discrete.dof_names;
    std::size_t found = 0;
    for (std::size_t j = 0; j < names.size(); ++j)
      for (std::size_t i = 0; i < msg.name.size() && i < msg.position.size(); ++i)
        if (msg.name[i] == names[j]) {
          measured_[j] = msg.position[i];
          ++found;
          break;
        }
    have_measured_ = found == names.size();
  }

  void on_goal(const std_msgs::msg::Float64MultiArray& msg) {
    try {
      if (discrete_ && msg.data.size() == discrete_->n_dof()) {
        discrete_->set_goal(msg.data.data());
      } else if (rhythmic_ && msg.data.size() == rhythmic_->n_dof()) {
        rhythmic_->set_baseline(msg.data.data());
      } else if (cartesian_ && msg.data.size() == 7) {
        cartesian_->set_goal(msg.data.data(), msg.data.data() + 3);
      } else {
        RCLCPP_WARN(get_logger(), "~/goal: %zu values do not fit the %s model", msg.data.size(),
                    file_.model_type.c_str());
      }
    } catch (const std::exception& e) {
      RCLCPP_WARN(get_logger(), "~/goal refused: %s", e.what());
    }
  }

  void tick() {
    const auto now = std::chrono::steady_clock::now();
    double dt = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    if (!(dt > 0.0) || dt > 10.0 * nominal_dt_) dt = nominal_dt_;  // a missed tick: no jump
    const rclcpp::Time stamp = this->now();
    if (discrete_) {
      dmpkit::DiscreteStepTerms terms;
      if (alpha_phase_stop_ > 0.0 && have_measured_) {
        terms.measured = measured_.data();
        terms.alpha_phase_stop = alpha_phase_stop_;
      }
      discrete_->step(dt, terms);
      publish_joints(stamp, discrete_->y(), discrete_->yd(), discrete_->ydd());
    } else if (rhythmic_) {
      rhythmic_->step(dt);
      publish_joints(stamp, rhythmic_->y(), rhythmic_->yd(), rhythmic_->ydd());
    } else if (cartesian_) {
      publish_pose(stamp, cartesian_->step(dt));
    } else {
      publish_pose(stamp, periodic_->step(dt));
    }
  }

  void publish_joints(const rclcpp::Time& stamp, const std::vector<double>& y,
                      const std::vector<double>& yd, const std::vector<double>& ydd) {
    joint_msg_.header.stamp = stamp;
    for (std::size_t j = 0; j < y.size(); ++j) {
      joint_msg_.position[j] = y[j];
      joint_msg_.velocity[j] = yd[j];
      joint_msg_.effort[j] = ydd[j];
    }
    joint_pub_->publish(joint_msg_);
  }

  void publish_pose(const rclcpp::Time& stamp, const dmpkit::CartesianState& s) {
    pose_msg_.header.stamp = stamp;
    pose_msg_.pose.position.x = s.position[0];
    pose_msg_.pose.position.y = s.position[1];
    pose_msg_.pose.position.z = s.position[2];
    pose_msg_.pose.orientation.w = s.orientation[0];
    pose_msg_.pose.orientation.x = s.orientation[1];
    pose_msg_.pose.orientation.y = s.orientation[2];
    pose_msg_.pose.orientation.z = s.orientation[3];
    twist_msg_.header.stamp = stamp;
    twist_msg_.twist.linear.x = s.velocity[0];
    twist_msg_.twist.linear.y = s.velocity[1];
    twist_msg_.twist.linear.z = s.velocity[2];
    twist_msg_.twist.angular.x = s.angular_velocity[0];
    twist_msg_.twist.angular.y = s.angular_velocity[1];
    twist_msg_.twist.angular.z = s.angular_velocity[2];
    pose_pub_->publish(pose_msg_);
    twist_pub_->publish(twist_msg_);
  }
};

int main(int argc, char** argv) {
  rclcpp::init(argc, argv);
  rclcpp::spin(std::make_shared<DmpkitRunnerNode>());
  rclcpp::shutdown();
  return 0;
}
