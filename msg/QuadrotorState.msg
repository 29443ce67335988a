# One quadrotor state sample (wire QuadrotorStateSample v4) as the recording process saw it: on
# /plant/state every publish, on /controller/state every state the controller took from the
# transport. The same events as State.msg.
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
float64[3] position
float64[3] velocity
float64[4] quaternion
float64[3] euler
float64[3] rates
float64[3] gyro
float64[3] accel
float64[4] applied_rotors
float64[3] reference_position
float64[3] reference_velocity
float64[3] reference_acceleration
float64 reference_yaw
float64[3] reference_attitude
float64 angle_limit
float64 omega_min
float64 omega_max
float64 mass
float64 gravity
float64 arm_length
float64 thrust_coefficient
float64 torque_coefficient
float64[4] spin
uint32 layout
uint32 reserved
uint64 fix_seq
float64[3] fix_position
float64[3] fix_velocity
float64 fix_yaw
