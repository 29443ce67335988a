"""The answering rules of docs/wire-format.md ("Answering rules"), kept once for every example
controller of either world, and the loop that serves a plant with one of them."""

import sys

from attitude_rt_wire import (
    STATE_FLAG_LAST,
    STATE_FLAG_PACED,
    TORQUE_STATUS_OK,
    TORQUE_STATUS_STATE_REJECTED,
    IdentitySample,
    create_node,
    monotonic_ns,
    open_notifier,
    open_service,
)


class RuleKeeper:
    """Answers state samples with command samples by the answering rules of docs/wire-format.md
    (R2 to R7; the transport takes the newest state, R1):

    - R2: a state it cannot use (another version, a non-finite value, an angle out of range, no
      period) is answered with status 1 and a zero command, its seq and t_pub_ns echoed as read;
    - R3: a republished state (lockstep, not PACED: the same seq and the same measurement as the
      state last stepped on) gets the same command again, echoing the new publish, stamped now;
      from a PACED plant it is not answered;
    - R4: seq 0 that is not such a republish is a new plant: the law starts over;
    - R5: any other seq not newer than the last is out of order: not answered;
    - R6: otherwise the law steps and its command answers with status 0.

    A world's controller gives `usable(state)`, `measurement(state)`, `step(state)` (the law's
    command), `restart_law()`, `command_sample(state, values, now_ns, status)` and `zero`."""

    zero = ()

    def __init__(self):
        self.last_state = None
        self.last_command = None
        self.answered = 0
        self.answered_again = 0
        self.restarts = 0
        self.refused = 0

    def answer(self, state, now_ns: int):
        """The command sample answering `state` at `now_ns`, or None for a state not to answer."""
        if not self.usable(state):
            self.refused += 1
            return self.command_sample(state, list(self.zero), now_ns, TORQUE_STATUS_STATE_REJECTED)
        last = self.last_state
        again = last is not None and state.seq == last.seq and self.measurement(state) == self.measurement(last)
        if again:
            if state.flags & STATE_FLAG_PACED:
                return None
            self.answered_again += 1
            return self.command_sample(state, self.last_command, now_ns, TORQUE_STATUS_OK)
        if last is not None and state.seq == 0:
            self.restarts += 1
            self.restart_law()
        elif last is not None and state.seq <= last.seq:
            return None
        # A copy: the state may live in shared memory that the transport reuses.
        self.last_state = type(state).from_buffer_copy(bytes(state))
        self.last_command = self.step(state)
        self.answered += 1
        return self.command_sample(state, self.last_command, now_ns, TORQUE_STATUS_OK)

    @staticmethod
    def is_last(state) -> bool:
        """Whether `state` is the run's last: answer it, then stop."""
        return bool(state.flags & STATE_FLAG_LAST)


def serve(prefix: str, state_type, command_type, controller, me: IdentitySample, timeout: float, name: str) -> int:
    """Serves the plant on `prefix`: takes each `state_type` sample, answers it with
    `controller`'s `command_type` sample and wakes a plant that waits for it, tells the plant
    who it is (`me`) once a plant is there and again for a new one, and returns 0 after the
    plant's last sample (1 after `timeout` seconds without a state)."""
    node = create_node()
    states = open_service(node, f"{prefix}/state", state_type).subscriber_builder().create()
    commands = open_service(node, f"{prefix}/torque", command_type).publisher_builder().create()
    # Wakes a plant that waits for the command's event (--wait event or hybrid).
    command_sent = open_notifier(node, f"{prefix}/torque")
    identities = open_service(node, f"{prefix}/identity", IdentitySample).publisher_builder().create()
    introduced = False
    last_heard = monotonic_ns()
    while monotonic_ns() - last_heard < timeout * 1e9:
        sample = states.receive()
        if sample is None:
            continue
        state = sample.payload().contents
        last_heard = monotonic_ns()
        restarts = controller.restarts
        answer = controller.answer(state, monotonic_ns())
        last = controller.is_last(state)
        del sample
        if answer is None:
            continue
        commands.send_copy(answer)
        command_sent.notify()
        if not introduced or controller.restarts != restarts:
            identities.send_copy(me)
            introduced = True
        if last:
            print(f"{name}: answered {controller.answered} states, {controller.answered_again} again, {controller.restarts} restarts")
            return 0
    print(f"{name}: no state for {timeout} s after {controller.answered} answers", file=sys.stderr)
    return 1
