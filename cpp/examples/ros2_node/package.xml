<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dmpkit_ros2_example</name>
  <version>0.1.0</version>
  <description>
    Example ROS 2 node that loads a dmpkit model file (JSON) and streams the movement it steps
    with the header-only dmpkit C++ runner: joint states for DiscreteDMP and RhythmicDMP models,
    poses and twists for CartesianDMP and PeriodicCartesianDMP models.
  </description>
  <maintainer email="dmpkit@example.org">dmpkit developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <depend>rclcpp</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
