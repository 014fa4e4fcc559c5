"""Topic names, frame names and QoS profiles of the USM node graph.

This module is the only place where these strings live; nodes, scripts and
tests import them from here. The topic table of docs/architecture.md mirrors it.

Frames (see also :mod:`usm_msgs_py.frames`):

* ``world``: inertial frame F_I, ENU-like with z up (REP-103). Depth is -z.
* ``base_link``: base frame F_b at the centre of mass of the centre link,
  x forward (towards the head), y left, z up (FLU).

QoS:

* state and command topics are reliable, volatile, keep-last 10, so that the
  lockstep simulator sees every command of every tick;
* latched topics (robot description, obstacles, path, goal) are reliable and
  transient-local with depth 1: a late subscriber still gets the last message.

``/usm/path`` and ``/usm/goal`` are what users send; ``/usm/path_active`` and
``/usm/goal_active`` are what the guidance accepted and follows, re-published
latched by the node that owns them (an empty path: stopped, holding). A
recorder started after a sender left still records the path in effect, and
the analysis reads the accepted one, never a rejected message.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# ROS node names (also the keys of a scenario's ``params:`` and of ``--set NODE.PARAM=V``)
SIM_NODE = "usm_sim"
WLOS_NODE = "wlos_guidance"
CONFIGURATION_NODE = "configuration_controller"
CA_PLANNER_NODE = "ca_planner"
DYNAMIC_CONTROLLER_NODE = "dynamic_controller"
THRUST_ALLOCATION_NODE = "thrust_allocation"
RECORDER_NODE = "usm_recorder"
NODE_NAMES = (SIM_NODE, WLOS_NODE, CONFIGURATION_NODE, CA_PLANNER_NODE,
              DYNAMIC_CONTROLLER_NODE, THRUST_ALLOCATION_NODE, RECORDER_NODE)

WORLD_FRAME = "world"
BASE_FRAME = "base_link"

ROBOT_DESCRIPTION = "/robot_description"
CLOCK = "/clock"
ODOM = "/usm/odom"
JOINT_STATES = "/usm/joint_states"
OBSTACLES = "/usm/obstacles"
PATH = "/usm/path"
GOAL = "/usm/goal"
PATH_ACTIVE = "/usm/path_active"
GOAL_ACTIVE = "/usm/goal_active"
# published only when a path or goal is accepted (latched): a start-up gate must not wait
# for them, since the path or goal sent may be refused
ON_ACCEPTANCE = (PATH_ACTIVE, GOAL_ACTIVE)
LOS = "/usm/los"
CMD_VEL = "/usm/cmd_vel"
JOINT_CMD = "/usm/joint_cmd"
# Path following among obstacles: the guidance's commands before the CA planner's
# whole-body filter (the WLOS and configuration nodes' CMD_VEL and JOINT_CMD, remapped)
NOMINAL_CMD_VEL = "/usm/nominal/cmd_vel"
NOMINAL_JOINT_CMD = "/usm/nominal/joint_cmd"
GUIDANCE_REMAPS = {CMD_VEL: NOMINAL_CMD_VEL, JOINT_CMD: NOMINAL_JOINT_CMD}
WRENCH_CMD = "/usm/wrench_cmd"
THRUST_CMD = "/usm/thrust_cmd"
THRUST = "/usm/thrust"
STATUS = "/usm/status"

STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
COMMAND_QOS = STATE_QOS
STATUS_QOS = STATE_QOS
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL)

# topic -> (message type name as "pkg/msg/Type", QoS profile)
TOPICS: dict[str, tuple[str, QoSProfile]] = {
    ROBOT_DESCRIPTION: ("std_msgs/msg/String", LATCHED_QOS),
    CLOCK: ("rosgraph_msgs/msg/Clock", STATE_QOS),
    ODOM: ("nav_msgs/msg/Odometry", STATE_QOS),
    JOINT_STATES: ("sensor_msgs/msg/JointState", STATE_QOS),
    OBSTACLES: ("visualization_msgs/msg/MarkerArray", LATCHED_QOS),
    PATH: ("nav_msgs/msg/Path", LATCHED_QOS),
    GOAL: ("geometry_msgs/msg/PointStamped", LATCHED_QOS),
    PATH_ACTIVE: ("nav_msgs/msg/Path", LATCHED_QOS),
    GOAL_ACTIVE: ("geometry_msgs/msg/PointStamped", LATCHED_QOS),
    LOS: ("geometry_msgs/msg/Vector3Stamped", STATE_QOS),
    CMD_VEL: ("geometry_msgs/msg/TwistStamped", COMMAND_QOS),
    JOINT_CMD: ("sensor_msgs/msg/JointState", COMMAND_QOS),
    NOMINAL_CMD_VEL: ("geometry_msgs/msg/TwistStamped", COMMAND_QOS),
    NOMINAL_JOINT_CMD: ("sensor_msgs/msg/JointState", COMMAND_QOS),
    WRENCH_CMD: ("geometry_msgs/msg/WrenchStamped", COMMAND_QOS),
    THRUST_CMD: ("sensor_msgs/msg/JointState", COMMAND_QOS),
    THRUST: ("sensor_msgs/msg/JointState", STATE_QOS),
    STATUS: ("diagnostic_msgs/msg/DiagnosticArray", STATUS_QOS),
}

# Topics that exist only in bags: the recorder derives them from recorded ones and
# writes them itself (usm_msgs_py.derived_topics; tf2_msgs has no Python wheel, so no
# node publishes /tf). Topic -> message type.
TF = "/tf"
THRUST_MARKERS = "/usm/thrust_markers"
DERIVED_TOPICS: dict[str, str] = {
    TF: "tf2_msgs/msg/TFMessage",
    THRUST_MARKERS: "visualization_msgs/msg/MarkerArray",
}

# ROS node -> the topics it publishes (the "publisher" column of the topic table).
# The runner releases a paused simulator only once the recorder has recorded a
# message of every one of these publishers, so no node's first messages are lost.
PUBLISHED_BY: dict[str, tuple[str, ...]] = {
    SIM_NODE: (ROBOT_DESCRIPTION, CLOCK, ODOM, JOINT_STATES, THRUST, OBSTACLES, STATUS),
    WLOS_NODE: (LOS, CMD_VEL, PATH_ACTIVE, STATUS),
    CONFIGURATION_NODE: (JOINT_CMD, STATUS),
    CA_PLANNER_NODE: (CMD_VEL, JOINT_CMD, GOAL_ACTIVE, STATUS),
    DYNAMIC_CONTROLLER_NODE: (WRENCH_CMD, STATUS),
    THRUST_ALLOCATION_NODE: (THRUST_CMD, STATUS),
    RECORDER_NODE: (STATUS,),
}
