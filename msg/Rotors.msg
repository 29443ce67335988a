# One rotor command sample (wire RotorSample v4): on /controller/torque every command sent, on
# /plant/torque every command the plant took from the transport, with what became of it. The
# same events as Torque.msg.
uint8 SENT=0
uint8 SENT_AGAIN=1
uint8 SENT_ZERO=2
uint8 TAKEN=3
uint8 EARLIER=4
uint8 REFUSED=5
uint8 UNJUDGED=6
# SENT (the law's answer), SENT_AGAIN (the last answer again, to a republished state), SENT_ZERO
# (zero torque answering a rejected state) (controller); TAKEN (the fresh torque of its sample:
# /plant/step says what was applied), EARLIER (an answer to an earlier state), REFUSED (reason
# says why), UNJUDGED (the run ended before its fate) (plant).
uint8 event
# With REFUSED: the torque rejection's code (docs/recording.md); else 0.
uint8 reason
# When it was sent (controller) or taken (plant), CLOCK_MONOTONIC [ns]; 0 in sim.
uint64 seen_ns
# Simulation time of the state it answers, seq times the period [ns].
uint64 t_sim_ns
# The sample's fields, as docs/wire-format.md gives them.
uint32 version
uint32 status
uint64 seq
uint64 state_t_pub_ns
uint64 t_pub_ns
float64[4] omega
