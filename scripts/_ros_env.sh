# Sourced by the scripts that join a live graph: discovery on this machine only and
# UDP transport, as the graph itself uses (usm_msgs_py.ros_domain.isolated_environment).
# ROS_DOMAIN_ID is inherited (0 when unset), so export the same one in every terminal.
unset ROS_LOCALHOST_ONLY
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export FASTDDS_BUILTIN_TRANSPORTS="${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}"
