"""Parameter descriptors for the nodes: description with units, range, read-only."""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def declare_table(node, rows) -> None:
    """Declare every parameter of ``rows`` (cocpg_ros/node_params.py) on ``node``."""
    for p in rows:
        node.declare_parameter(p.name, p.declared_default, descriptor_of(p))


def descriptor_of(p) -> ParameterDescriptor:
    """
    Return the descriptor of the table row ``p`` (a :class:`~cocpg_ros.node_params.NodeParam`).

    Numbers get the range rclpy enforces itself; an array's element range is in its text
    (rclpy applies ranges to scalars only) and checked by the node.
    """
    ranged = p.kind in ('double', 'integer') and p.low is not None
    text = p.text
    if p.kind == 'double_array' and p.low is not None:
        text += f'; each within [{p.low:g}, {p.high:g}]'
    return descriptor(text, lo=p.low if ranged else None, hi=p.high if ranged else None,
                      integer=p.kind == 'integer', read_only=p.read_only)


def descriptor(description, lo=None, hi=None, integer=False, read_only=False):
    """
    Return a ParameterDescriptor; with ``lo``/``hi`` a closed range rclpy enforces itself.

    ``integer`` selects an IntegerRange (step 1), otherwise a FloatingPointRange (step 0:
    any value in the range).
    """
    d = ParameterDescriptor(description=description, read_only=read_only)
    if lo is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def _parameter_problem(node, msg) -> str:
    """Return why the parameter message ``msg`` cannot be set on ``node``, or ''."""
    from rclpy.parameter import Parameter
    types = {t.value: t.name for t in Parameter.Type}
    if msg.value.type not in types:
        allowed = ', '.join(f'{v} ({n})' for v, n in sorted(types.items()))
        return (f'parameter {msg.name!r}: {msg.value.type} is not a parameter type; '
                f'allowed: {allowed}')
    if not node.has_parameter(msg.name):
        known = ', '.join(sorted(node.list_parameters([], 0).names))
        return f'unknown parameter {msg.name!r} for node {node.get_name()!r}; known: {known}'
    if (msg.name == 'use_sim_time' and msg.value.type == Parameter.Type.BOOL.value
            and msg.value.bool_value != node.get_parameter('use_sim_time').value):
        return ('use_sim_time is fixed at start (--ros-args -p use_sim_time:=true): switched '
                'live, the stamps would jump to the other clock and, without /clock, the '
                'samples would stop')
    return ''


def guard_parameter_services(node) -> None:
    """
    Make ``node``'s set_parameters services answer a malformed request instead of failing.

    rclpy's own callbacks (rclpy 7, Jazzy) raise ValueError on a parameter whose type field
    is not a ``ParameterType`` (any client can send one), and the exception ends
    ``rclpy.spin`` and so the node; they let an undeclared parameter named '' through (and
    declare it), and their reason for other undeclared names lists no name.  And
    ``use_sim_time`` switched live moves the sample loop to another clock: the stamps jump by
    decades and, with no /clock, the samples stop.  Each parameter is checked here first: a
    bad one gets ``successful=False`` and a reason saying what was wrong and what is
    allowed; the others go to rclpy as before.  For nodes that do not allow undeclared
    parameters (both of ours).  Guarding twice changes nothing.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rcl_interfaces.srv import SetParameters, SetParametersAtomically

    def one_by_one(original):
        def callback(request, response):
            for msg in request.parameters:
                why = _parameter_problem(node, msg)
                if why:
                    result = SetParametersResult(successful=False, reason=why)
                else:
                    result = original(SetParameters.Request(parameters=[msg]),
                                      SetParameters.Response()).results[0]
                response.results.append(result)
            return response
        return callback

    def atomically(original):
        def callback(request, response):
            why = '; '.join(filter(None, (_parameter_problem(node, m)
                                          for m in request.parameters)))
            if why:
                response.result = SetParametersResult(successful=False, reason=why)
                return response
            return original(request, response)
        return callback

    for srv in node.services:
        if getattr(srv.callback, 'guarded', False):
            continue  # guarded already (the node guards itself; run_node asks again)
        if srv.srv_type is SetParameters:
            srv.callback = one_by_one(srv.callback)
        elif srv.srv_type is SetParametersAtomically:
            srv.callback = atomically(srv.callback)
        else:
            continue
        srv.callback.guarded = True
