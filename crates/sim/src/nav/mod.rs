//! Navigation tasks executed in the simulator: planning, visual homing, outcomes (to be written).
