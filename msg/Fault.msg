# One request of the live fault service (/plant/fault), as the plant took it before sample
# at_sample, and its answer. The spec's fields are those of the wire FaultSpec.
uint64 seen_ns
uint64 at_sample
uint32 op
uint32 status
# The first sample the fault covers (an accepted add), else the sample at_sample.
uint64 first_sample
uint32 target
uint32 kind
uint32 axes
uint32 present
float64 value
uint64 seed
float64 start
float64 duration
