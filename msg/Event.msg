# A change in the life of the loop (/plant/event, /controller/event).
uint8 PEER_LOST=0
uint8 RESTARTED=1
uint8 REJOINED=2
uint8 STOPPED=3
uint8 WITHHELD=4
# PEER_LOST (the other process was found gone), RESTARTED (controller: a new plant started
# over), REJOINED (controller: the law joined again at the measured state after missed samples),
# STOPPED (SIGINT or SIGTERM), WITHHELD (plant: a fault kept this sample's state back).
uint8 kind
# When, CLOCK_MONOTONIC [ns], and the sample it concerns.
uint64 seen_ns
uint64 seq
