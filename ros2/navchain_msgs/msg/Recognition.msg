# One landmark the robot recognizes now (docs/ROS2.md, docs/ROBOT_API.md section 3).
# landmark: the world index of the landmark (0 .. landmark_count - 1 of the team's genesis).
uint32 landmark
# quality: in (0, 1]; the ledger keeps it to 1/10000.
float32 quality
