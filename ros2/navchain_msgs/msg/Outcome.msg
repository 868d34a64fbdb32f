# How a route went (the robot API's outcome). Published on <namespace>/navchain/outcome.
# robots, landmarks: the route followed, as navchain/plan returned it (this robot first).
uint32[] robots
uint32[] landmarks
# true: reached. false: failed at hop `hop` (0-based).
bool reached
uint32 hop
# The landmark found absent, or -1 (the hop failed without a lie).
int64 absent_landmark
# Who claimed the absent landmark, or -1 for the default (the robot homed toward).
int64 claimant
