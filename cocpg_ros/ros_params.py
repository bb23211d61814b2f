"""Parameter descriptors for the nodes: description with units, range, read-only."""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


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
