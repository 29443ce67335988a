# One sample of the plant (/plant/step): the fresh torque it was given and what it applied over
# the period from t to t plus the period. Replaying these from the recorded settings reproduces
# every published state.
uint8 FRESH=0
uint8 HELD=1
uint8 ZERO=2
uint8 ACTUATION_OK=0
uint8 NON_FINITE=1
uint8 OVER_LIMIT=2
# When the step ended, CLOCK_MONOTONIC [ns]; 0 in sim.
uint64 seen_ns
# The sample k and its time t_k [s].
uint64 k
float64 t
# Whether a torque passed the wire's checks in time for this sample, and which (else zeros).
bool has_fresh
float64[3] fresh
# What was applied: FRESH, HELD (the last applied torque) or ZERO, and the torque [N m].
uint8 action
float64[3] torque
# Why the actuation refused the fresh torque: ACTUATION_OK, NON_FINITE or OVER_LIMIT.
uint8 refused
# Whether a torque_link fault dropped the fresh torque on its way.
bool torque_dropped
# Whether no answer came at all (a silence, unlike a wrong answer).
bool silent
# Consecutive samples without a fresh torque, this one included.
uint32 consecutive
