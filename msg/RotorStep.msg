# One sample of the quadrotor plant (/plant/step): the fresh rotor commands it was given and what
# it applied over the period from t to t plus the period. Replaying these from the recorded
# settings reproduces every published state.
uint8 FRESH=0
uint8 HELD=1
uint8 ZERO=2
uint8 ACTUATION_OK=0
# When the step ended, CLOCK_MONOTONIC [ns]; 0 in sim.
uint64 seen_ns
# The sample k and its time t_k [s].
uint64 k
float64 t
# Whether rotor commands passed the wire's checks in time for this sample, and which (else
# zeros) [rad/s].
bool has_fresh
float64[4] fresh
# What was applied: FRESH, HELD (the last applied commands) or ZERO (the hover speeds), and the
# commands [rad/s], before the plant's clip to its rotor limits.
uint8 action
float64[4] rotors
# Why the plant refused the fresh commands: ACTUATION_OK, or the torque rejection's code
# (docs/recording.md).
uint8 refused
# Whether a torque_link fault dropped the fresh commands on its way.
bool torque_dropped
# Whether no answer came at all (a silence, unlike a wrong answer).
bool silent
# Consecutive samples without fresh commands, this one included.
uint32 consecutive
