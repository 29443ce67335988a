# One request of the live fault service (/plant/fault), as the plant took it before sample
# at_sample, and its answer; or a fault window that began or ended at sample at_sample. The
# spec's fields are those of the wire FaultSpec.
uint32 ADD=1
uint32 CLEAR=2
uint32 LIST=3
uint32 STARTED=4
uint32 ENDED=5
uint64 seen_ns
uint64 at_sample
# ADD, CLEAR, LIST: a request (the fault service's op codes); STARTED, ENDED: a window's edge.
uint32 op
# A request's answer (0: done); 0 for an edge.
uint32 status
# The first sample the fault covers (an accepted add), else the sample at_sample.
uint64 first_sample
# The fault's slot in the plant's schedule (an edge), else 0.
uint32 slot
uint32 target
uint32 kind
uint32 axes
uint32 present
float64 value
uint64 seed
float64 start
float64 duration
