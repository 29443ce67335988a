# One state sample (wire StateSample v3) as the recording process saw it: on /plant/state every
# publish, on /controller/state every state the controller took from the transport.
uint8 PUBLISHED=0
uint8 REPUBLISHED=1
uint8 STEPPED=2
uint8 RESTARTED=3
uint8 REJECTED=4
uint8 IGNORED=5
uint8 REANSWERED=6
uint8 SUPERSEDED=7
# What the process did: PUBLISHED, REPUBLISHED (plant); STEPPED, RESTARTED (a new plant: the law
# started over, then stepped), REJECTED, IGNORED (not newer), REANSWERED, SUPERSEDED (controller).
uint8 event
# With REJECTED: the state rejection's code (docs/recording.md); else 0.
uint8 reason
# How many older states this one superseded in the same read (controller).
uint64 superseded
# When it was published (plant) or taken (controller), CLOCK_MONOTONIC [ns]; 0 in sim.
uint64 seen_ns
# The sample's fields, as docs/wire-format.md gives them.
uint32 version
uint32 flags
uint64 seq
uint64 t_sim_ns
uint64 t_pub_ns
uint64 period_ns
float64[3] angle
float64[3] rate
float64[3] applied_torque
float64[3] setpoint
float64[3] reference_angle
float64[3] reference_rate
float64[3] barrier
float64[3] angle_limit
float64[3] torque_limit
float64[3] inertia
float64 arm_length
