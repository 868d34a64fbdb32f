# What the robot recognizes now, and where it is if it knows (the robot API's observe).
# Published on <namespace>/navchain/observe; the node signs an Observe for each one it accepts
# and answers on <namespace>/navchain/replies.
std_msgs/Header header
# At most 4096, each landmark at most once.
Recognition[] recognitions
# When true, pose (metres in the team's world frame, yaw from the orientation) is kept and
# published in the node's telemetry; it is not put on the ledger.
bool pose_known
geometry_msgs/Pose pose
