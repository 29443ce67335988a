# One live statistics snapshot (wire StatsSample v1) as the process published it on P/stats,
# about ten times a second: /plant/stats, /controller/stats (docs/wire-format.md, "Statistics").
# Latencies are [ns]; "total" is since the loop's first cycle, "second" the last whole second.
uint32 version
uint32 role
uint64 seq
uint64 t_pub_ns
uint64 period_ns
uint64 cycles
uint32 flags
uint32 fifo_priority
int32 cpu
uint32 silent_cycles
float64 cpu_percent
# The histograms' names in slot order (plant: round_trip, wake_up_error, period_jitter;
# controller: compute, state_one_way, and an empty name for the unused slot).
string[3] histogram
uint64[3] total_count
uint64[3] total_p50_ns
uint64[3] total_p90_ns
uint64[3] total_p99_ns
uint64[3] total_p99_9_ns
uint64[3] total_p99_99_ns
uint64[3] total_max_ns
uint64[3] second_count
uint64[3] second_p50_ns
uint64[3] second_p90_ns
uint64[3] second_p99_ns
uint64[3] second_p99_9_ns
uint64[3] second_p99_99_ns
uint64[3] second_max_ns
# Misses so far by class: own_overrun, preempted, machine_stall, peer_late.
uint64[4] misses
uint64 outages
# The plant's latest sample (with the tracking flag, 16): time [s], angle, set-point, reference
# psi1 [rad], torque applied [N m], angle limits [rad], torque limit [N m].
float64 t
float64[3] angle
float64[3] setpoint
float64[3] reference
float64[3] torque
float64[3] angle_limit
float64 torque_limit
