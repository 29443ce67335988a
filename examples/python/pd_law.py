"""The PD law of the example controllers: a torque towards the state's set-point."""

# Torque-to-acceleration gains l/I of the nominal airframe (paper Table 1) [1/(kg m)].
INPUT_GAIN = (0.225 / 4.856e-3, 0.225 / 4.856e-3, 0.225 / 8.801e-3)


def pd_torque(state, kp: float, kd: float):
    """Per axis the torque [N m] giving the angular acceleration kp·(θd − x1) − kd·x2."""
    return [(kp * (state.setpoint[i] - state.angle[i]) - kd * state.rate[i]) / INPUT_GAIN[i] for i in range(3)]
