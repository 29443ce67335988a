# One outage of control (/plant/outage): samples without a fresh torque, from the first to the
# fresh torque that ended it, as the plant's report lists them.
float64 from_t
float64 detected_t
bool peer_dead
uint64 cycles
bool resumed
float64 resumed_t
float64 from_wall_s
bool ended
float64 wall_s
