"""
cocpg_lifecycle_node: the COCPG generator as a managed (lifecycle) node.

``ros2 run cocpg_ros cocpg_lifecycle_node --ros-args --params-file config/cocpg.yaml``, then
``ros2 lifecycle set /cocpg configure`` and ``ros2 lifecycle set /cocpg activate`` (or
``ros2 launch cocpg_ros cocpg.launch.py lifecycle:=true autostart:=true``).

The same node as ``cocpg_node`` (node name ``cocpg``, the same parameters, topics and
services: the class is :class:`~cocpg_ros.cocpg_node.CocpgNode` on top of
``rclpy.lifecycle.LifecycleNode``), plus the standard lifecycle services
(``~/change_state``, ``~/get_state``, ``~/get_available_states``,
``~/get_available_transitions``, ``~/get_transition_graph``) and ``~/transition_event``.
It publishes on ``~/reference`` (and ``~/phase``, ``~/commands``) only while active:

- unconfigured: nothing is published; parameters can be set (checked as always);
- configure: the parameters are checked again and the locked cycle of the shape is made
  sure of (calibrated), the output is set back to its start; nothing is published;
- activate: refused (the node stays inactive, the reason in the log and as ERROR on
  /diagnostics) when ``start_pose: measured`` has no recent measurement inside the
  position limits; otherwise the first sample is the start pose at zero speed and the
  output blends from there into the gait (``start_enabled``) or into the standing pose;
- deactivate: the output blends to the standing pose over ``transition_time`` (the path
  of ``~/enable false``), the last sample stands still there, then nothing is published;
- cleanup, shutdown: from active, the same blend first; then nothing is published.

While nothing is published, ``~/perturb``, ``~/reset_phase`` and ``~/enable`` are refused
with the reason.  A params file the node cannot use stops it at start (exit 1, one line
naming the value), as it stops ``cocpg_node``: so the unconfigured node always holds valid
parameters.
"""


from cocpg_ros import params_file
from cocpg_ros.cocpg_node import CocpgNode, ConfigError
from cocpg_ros.fixed_rate import run_node
from cocpg_ros.handoff import HandoffTimeout
from cocpg_ros.params_file import ParamsFileError
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

# The deactivate blend may take this much longer than transition_time (the limits may slow
# it) before the node stops publishing anyway (s).
STOP_MARGIN_S = 1.0


class CocpgLifecycleNode(CocpgNode, LifecycleNode):
    """The COCPG generator as a lifecycle node; ``**kwargs`` go to ``LifecycleNode``."""

    MANAGED = True

    def __init__(self, **kwargs):
        self._configured = False
        self._active = False
        super().__init__(**kwargs)

    # -- what the shared node asks -------------------------------------------------------

    def _state_label(self) -> str:
        return self._state_machine.current_state[1]

    def _why_not_publishing(self) -> str:
        if self._start_problem:
            return (f'the node is {self._state_label()} and publishes nothing: '
                    f'{self._start_problem}')
        return (f'the node is {self._state_label()} and publishes nothing; activate it '
                f'first (ros2 lifecycle set /{self.get_name()} activate)')

    def _listening(self) -> bool:
        # Measurements are needed only to activate from the measured pose.
        return self._configured and not self._publishing

    # -- transitions (executor thread) ---------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Check the parameters, calibrate the cycle, set the output back to its start."""
        try:
            cfg = self._config_from({})
        except ConfigError as e:
            self.get_logger().error(f'configure refused: {e}')
            self._start_problem = f'configure refused: {e}'
            return TransitionCallbackReturn.FAILURE
        self._accepted = cfg

        def back_to_start():  # on the sample thread, between two samples
            self._ref.limits = cfg['limits']
            self._ref.set_params(cfg['params'])
            self._ref.restart(None, False)

        try:
            self._commands.call(back_to_start)
        except HandoffTimeout as e:
            self.get_logger().error(f'configure refused: {e}')
            self._start_problem = f'configure refused: {e}'
            return TransitionCallbackReturn.FAILURE
        self._configured = True
        self._start_problem = ''
        self._start.listen(True)
        self.get_logger().info(f'configured (start_pose {self._start.mode}); activate to '
                               'publish')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start publishing from the start pose, or refuse with the reason."""
        why = self._start_check()
        if why:
            self._start_problem = why
            self.get_logger().error(f'activate refused: {why}')
            return TransitionCallbackReturn.FAILURE
        # The sample thread starts within a few ticks (cocpg_node.CocpgNode._try_start),
        # from the newest measurement: the executor must not wait here, or it would take
        # no measurement meanwhile.
        self._start_problem = ''
        self._active = True
        self._want_publishing = True
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Blend to the standing pose, hold it still, then stop publishing."""
        self._stop(state)
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Back to unconfigured: nothing published, no measurements taken."""
        self._configured = False
        self._start_problem = ''
        self._start.listen(False)
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Blend out first if active, then publish nothing."""
        if self._active:
            self._stop(state)
        self._configured = False
        self._start.listen(False)
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop publishing (standing first if possible) after a transition raised; unconfigure."""
        self.get_logger().error(f'a transition from {state.label} failed; stopping')
        if self._publishing:
            self._stop(state)
        self._configured = False
        return TransitionCallbackReturn.SUCCESS

    def _stop(self, state: LifecycleState) -> None:
        self._active = False
        self._want_publishing = False
        self._stop_publishing(self._ref.transition_time + STOP_MARGIN_S)
        self.get_logger().info(f'stopped publishing ({state.label} -> '
                               f'{self._state_label()}), standing')


def main(args=None):
    """Run the lifecycle node until Ctrl-C or shutdown; exit 1 naming a bad parameter."""
    return run_node(CocpgLifecycleNode, 'cocpg_lifecycle_node',
                    (ConfigError, ParamsFileError), args, preflight=params_file.preflight)


if __name__ == '__main__':
    from cocpg_ros.stop_signals import exit_now
    exit_now(main())  # the node has stopped: no finalization to wait for
