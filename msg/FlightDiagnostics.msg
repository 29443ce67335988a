# What the flight stack reported of one state (wire FlightDiagnosticsSample v4), as the controller
# sent it (/controller/diagnostics).
uint64 seen_ns
# The sample's fields, as docs/wire-format.md gives them.
uint32 version
uint32 mixer
uint64 seq
uint64 t_pub_ns
float64[3] lambda1
float64[3] attitude
float64 thrust
float64[3] estimate
