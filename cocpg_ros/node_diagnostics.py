"""
The generator node's /diagnostics: one status a second from one snapshot of the reference.

:class:`NodeDiagnostics` is a part of :class:`cocpg_ros.cocpg_node.CocpgNode` (a mixin of its
methods, on the executor thread): the loop's health (cocpg_ros/fixed_rate.py), the
reference's status taken by the sample thread between two samples, the limiter's events,
the sync's state and warnings (cocpg_ros/sync_wiring.py), and why the node publishes
nothing when it does not.
"""

from cocpg_core.reference import JOINTS
from cocpg_ros.handoff import HandoffTimeout
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


class NodeDiagnostics:
    """The diagnostics methods of the generator node (see the module docstring)."""

    def _publish_diagnostics(self):
        self._start.listen(self._listening())
        loop_level, loop_problems, loop_values = self._sampler.health()
        try:  # one consistent snapshot, taken by the sample thread between two samples
            st = self._commands.call(self._ref.status)
        except HandoffTimeout as e:
            self._publish_loop_error(f'no status: {e}', loop_values)
            return
        lim, lim_prev = st['limit_events'], self._limit_events_seen
        self._limit_events_seen = lim

        warnings = []
        if lim - lim_prev:
            warnings.append(f'output limits acted in {lim - lim_prev} samples')
        sync_warning = self._sync.warning()
        if sync_warning:
            warnings.append(sync_warning)
        level = DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        message = '; '.join(warnings) or ('generating' if st['enabled'] else
                                          'standing (disabled)')
        if st['fault']:
            level, message = DiagnosticStatus.ERROR, f'holding last safe reference: {st["fault"]}'
        if loop_level == DiagnosticStatus.ERROR:
            level, message = loop_level, '; '.join(loop_problems)
        elif loop_problems:
            level = max(level, loop_level)
            message = '; '.join([message] + loop_problems)
        if not self._publishing:  # not started, waiting or inactive
            if self._start_problem:
                level, message = DiagnosticStatus.ERROR, f'not publishing: {self._start_problem}'
            else:
                message = f'not publishing: {self._why_not_publishing()}'
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: reference generator',
                                  message=message, hardware_id=self.get_fully_qualified_name())
        values = dict(loop_values)
        values.update({
            'limit_events': str(lim), 'limit_events_last_period': str(lim - lim_prev),
            'limits_active': ','.join(j for j, a in zip(JOINTS, st['limit_active']) if a) or '-',
            'integrator_guard_events': str(st['guard_events']),
            'integrator_faults': str(st['integrator_faults']),
            'enabled': str(st['enabled']), 'in_transition': str(st['in_transition']),
            'omega_hz': f'{st["omega"]:.4f}', 'phase': f'{st["phase"]:.3f}',
            'publishing': str(self._publishing), 'start_pose': self._start.mode,
            'braking': ','.join(j for j, b in zip(JOINTS, st['braking']) if b) or '-',
            'commands_taken': str(self._commands.applied),
            'command_errors': str(self._commands.failed),
        })
        values.update(self._sync.diagnostics())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self._publish_status(status)

    def _publish_loop_error(self, message: str, values: dict) -> None:
        self._publish_status(DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name=f'{self.get_name()}: reference generator',
            message=message, hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=v) for k, v in values.items()]))

    def _publish_status(self, status) -> None:
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)
