# The control law's diagnostics for one state (wire DiagnosticsSample v3), per axis roll, pitch,
# yaw, as the controller sent them (/controller/diagnostics).
uint64 seen_ns
uint32 version
uint32 flags
uint64 seq
uint64 t_pub_ns
float64[3] lambda1
float64[3] lambda2
float64[3] psi1
float64[3] psi2
float64[3] sliding
float64[3] robust_input
float64[3] mrac_input
float64[3] disturbance_estimate
float64[3] h_1
float64[3] h_2
float64[3] h1
float64[3] h2
float64[3] xi_hat_1
float64[3] xi_hat_2
uint32[3] projection_hit
