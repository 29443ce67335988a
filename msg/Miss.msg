# One deadline miss with its class and evidence (/plant/miss, /controller/miss), as the miss
# journal (--miss-log) has it.
uint64 t_ns
uint64 seq
string kind
string class
uint64 count
uint64 excess_ns
uint64 wall_ns
uint64 cpu_ns
uint64 involuntary_switches
uint64 run_delay_ns
uint64 steal_ns
