"""
Helpers shared by the benchmarks: child processes, streams recorded, table cells.

Progress lines, child processes and their CPU time, a subscriber that records streams, an
earlier version of a file from git, and table cells.

Imported by the scripts in this folder as ``bench_common`` (the script's folder is on
``sys.path`` when it runs).
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLK_TCK = os.sysconf('SC_CLK_TCK')
STOP_TIMEOUT_S = 10.0     # SIGINT, then kill after this long


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


def progress_printer(tag):
    """Return a function that prints ``[tag HH:MM:SS] msg`` on stderr, flushed."""
    def progress(msg):
        print(f'[{tag} {time.strftime("%H:%M:%S")}] {msg}', file=sys.stderr, flush=True)
    return progress


def child_env():
    """
    Return the environment for the child processes: the repository on PYTHONPATH.

    With the shipped Fast DDS profile (config/fastdds.xml) unless the environment names
    one, as the launch files and the tests run.
    """
    env = dict(os.environ)
    env['PYTHONPATH'] = ROOT + os.pathsep + env.get('PYTHONPATH', '')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    from cocpg_ros import dds_profile
    return dds_profile.environment(env)


def cpu_seconds(pid, tid=None):
    """
    Return utime + stime of a process in seconds, from ``/proc/<pid>/stat``.

    Parameters
    ----------
    pid : int
        Process id.
    tid : int or None
        A thread id: the time of that thread of ``pid`` alone; None for the whole process.

    Returns
    -------
    float
        User plus system CPU time consumed so far (s); NaN if the process is gone.

    """
    try:
        path = f'/proc/{pid}/stat' if tid is None else f'/proc/{pid}/task/{tid}/stat'
        with open(path) as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    # fields[0] is field 3 (state); utime and stime are fields 14 and 15.
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def stop(proc, name, sig=signal.SIGINT, timeout=STOP_TIMEOUT_S, say=None):
    """
    Stop a child with a signal, killing it if it does not exit in time.

    Parameters
    ----------
    proc : subprocess.Popen
        The child.
    name : str
        Its name, for the progress line.
    sig : int
        The signal (SIGINT, as Ctrl-C, by default).
    timeout : float
        How long to wait for it to exit (s).
    say : callable or None
        Prints the progress line (default: to stderr).

    """
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            (say or _say)(f'{name} did not exit {timeout:g} s after signal {sig}; killing it')
            proc.kill()
            proc.wait()


def file_from_git(commit, path):
    """
    Return the text of ``path`` (relative to the repository root) at ``commit``, from git.

    For a baseline that is an earlier version of the code: taken at run time, so that no
    frozen copy is kept.  Exits with a message that says what is needed when the repository
    is not a git checkout, git is missing or the commit is not there.
    """
    try:
        done = subprocess.run(['git', '-C', ROOT, 'show', f'{commit}:{path}'],
                              capture_output=True, text=True, check=False)
    except OSError as e:
        raise SystemExit(f'the baseline is {path} of commit {commit}, read with git at run time: '
                         f'git is needed on PATH ({e})') from e
    if done.returncode != 0:
        raise SystemExit(f'the baseline is {path} of commit {commit}, read with git at run time: '
                         f'{ROOT} must be a git checkout that has that commit '
                         f'(git says: {done.stderr.strip()})')
    return done.stdout


def tail(path, n=15):
    """
    Return the last ``n`` lines of a text file.

    Parameters
    ----------
    path : str
        The file.
    n : int
        Number of lines.

    Returns
    -------
    str
        The lines, joined.

    """
    try:
        with open(path, errors='replace') as f:
            return ''.join(f.readlines()[-n:])
    except OSError:
        return ''


# Row labels of the stream and diagnostics metrics (stream_metrics, diag_metrics) that
# every node benchmark prints the same way: (label, metric, format).
DELAY_ROWS = [
    ('Receive delay p50 (us)', 'delay_p50', '.0f'),
    ('Receive delay p99 (us)', 'delay_p99', '.0f'),
    ('Receive delay max (us)', 'delay_max', '.0f'),
    ('Receive delays > 1 ms', 'delay_over_1ms', 'd'),
]
LATENESS_ROWS = [
    ('Diagnostics messages in window', 'diag_n', 'd'),
    ('Node lateness p50, median over messages (us)', 'late_p50', '.0f'),
    ('Node lateness p99, median over messages (us)', 'late_p99', '.0f'),
    ('Node lateness p99, worst message (us)', 'late_p99_worst', '.0f'),
]


def record_streams(out_dir, node_name, streams, diag_keys, diag_match, depth):
    """
    Subscribe to ``streams`` and ``/diagnostics`` until SIGINT, then save what came as .npy.

    Parameters
    ----------
    out_dir : str
        Existing directory for ``<name>.npy`` per stream and ``diag.npy``; ``ready`` is
        created there when the first message of the first stream arrives.
    node_name : str
        Name of the subscribing node.
    streams : sequence of (name, message type, topic, stamped)
        A stamped stream is saved as int64 rows (header stamp ns, receive ns from
        ``time.time_ns()``), another as the receive times alone.
    diag_keys : sequence of str
        The diagnostics values kept: one float64 row per status (receive time s, then
        these values, NaN where missing).
    diag_match : callable
        ``diag_match(status, values)``: whether a status (``values`` its dict) is kept.
    depth : int
        Depth of the streams' reliable subscriptions.

    Returns
    -------
    int
        Exit status, 0.

    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    rclpy.init()
    node = Node(node_name)
    got = {name: [] for name, _, _, _ in streams}
    diag = []
    ready_path = os.path.join(out_dir, 'ready')
    first = streams[0][0]

    def taker(name, stamped):
        rows = got[name]

        def on_msg(msg):
            t = time.time_ns()
            if name == first and not rows:
                open(ready_path, 'w').close()
            if stamped:
                rows.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, t))
            else:
                rows.append(t)
        return on_msg

    def on_diag(msg):
        t = time.time()
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if diag_match(status, values):
                diag.append([t] + [float(values.get(k, 'nan')) for k in diag_keys])

    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    for name, msg_type, topic, stamped in streams:
        node.create_subscription(msg_type, topic, taker(name, stamped), qos)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for name, _, _, stamped in streams:
            a = np.array(got[name], dtype=np.int64)
            np.save(os.path.join(out_dir, f'{name}.npy'), a.reshape(-1, 2) if stamped else a)
        np.save(os.path.join(out_dir, 'diag.npy'),
                np.array(diag, dtype=np.float64).reshape(-1, 1 + len(diag_keys)))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def metric_cell(m, label, key, spec):
    """
    Return the table cell of one metric row: ``fmt(m[key], spec)``, or a composite row.

    The composite rows (``key`` None) that every node benchmark has: "Unique ..." (unique /
    expected stamps) and the re-anchors / loop errors (a dash without diagnostics).
    """
    if key is not None:
        return fmt(m[key], spec)
    if label.startswith('Unique'):
        return f'{m["unique"]} / {m["expected"]}'
    if m['reanchors'] is None:
        return '-'
    return f'{m["reanchors"]} / {m["loop_errors"]}'


def fmt(value, spec):
    """
    Format a number for a table cell; NaN and None become a dash.

    Parameters
    ----------
    value : float, int or None
        The number.
    spec : str
        Format specification, e.g. ``'.1f'``.

    Returns
    -------
    str
        The cell text.

    """
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return '-'
    return format(value, spec)


def stream_metrics(rows, t0_ns, t1_ns, rate_hz):
    """
    Return loss, grid and delay metrics of a stamped stream received in a window.

    Parameters
    ----------
    rows : numpy.ndarray, shape (n, 2)
        Header stamp and receive time of each message (ns).
    t0_ns, t1_ns : int
        The measured window, in receive time (ns).
    rate_hz : int
        Nominal rate: the stamps should lie on its grid.

    Returns
    -------
    dict
        ``window_s``, ``received``, ``recv_rate``, ``unique``, ``duplicates``, ``stamp_rate``,
        ``expected``, ``lost``, ``off_grid``, ``delay_p50``/``_p99``/``_max`` and
        ``delay_over_1ms`` (us), ``bin_p50_min``/``_max`` (median delay of each second),
        ``max_gap_ms``, and ``unique_stamps`` (the array).

    """
    window_s = (t1_ns - t0_ns) / 1e9
    sel = (rows[:, 1] >= t0_ns) & (rows[:, 1] < t1_ns)
    stamps, recv = rows[sel, 0], rows[sel, 1]
    if len(stamps) < 2:
        raise RuntimeError('fewer than 2 messages received in the window')
    unique = np.unique(stamps)
    span_ns = int(unique[-1] - unique[0])
    period_ns = 1_000_000_000 // rate_hz
    expected = int(round(span_ns / period_ns)) + 1
    delay_us = (recv - stamps) / 1e3
    gaps_ms = np.diff(np.sort(recv)) / 1e6
    bins = (recv - t0_ns) // 1_000_000_000
    bin_p50 = [float(np.median(delay_us[bins == b])) for b in np.unique(bins)]
    return {
        'window_s': window_s,
        'received': int(len(stamps)),
        'recv_rate': len(stamps) / window_s,
        'unique': int(len(unique)),
        'duplicates': int(len(stamps) - len(unique)),
        'stamp_rate': (len(unique) - 1) / (span_ns / 1e9),
        'expected': expected,
        'lost': expected - len(unique),
        'off_grid': int(np.count_nonzero((unique - unique[0]) % period_ns)),
        'delay_p50': float(np.percentile(delay_us, 50)),
        'delay_p99': float(np.percentile(delay_us, 99)),
        'delay_max': float(np.max(delay_us)),
        'delay_over_1ms': int(np.count_nonzero(delay_us > 1000.0)),
        'bin_p50_min': min(bin_p50),
        'bin_p50_max': max(bin_p50),
        'max_gap_ms': float(np.max(gaps_ms)) if len(gaps_ms) else float('nan'),
        'unique_stamps': unique,
    }


def diag_metrics(diag, keys, t0_ns, t1_ns, target_p99_us):
    """
    Summarise the node's ``/diagnostics`` lateness values received in a window.

    Parameters
    ----------
    diag : numpy.ndarray, shape (n, 1 + len(keys))
        Receive time (s) and the values of ``keys`` of each diagnostics message.
    keys : sequence of str
        The value names, in column order; must include the ``tick_lateness_*_us`` ones,
        ``clock_reanchors`` and ``loop_errors``.
    t0_ns, t1_ns : int
        The measured window (ns).
    target_p99_us : float
        The p99 target, for the count of messages above it.

    Returns
    -------
    (dict, dict or None)
        The metrics (``diag_n``, ``late_p50``, ``late_p99``, ``late_p99_worst``,
        ``late_p99_over``, ``late_max``, ``reanchors``, ``loop_errors``; NaN or None without
        diagnostics) and the columns in the window by key (None without diagnostics).

    """
    d = diag[(diag[:, 0] >= t0_ns / 1e9) & (diag[:, 0] < t1_ns / 1e9)] if len(diag) else diag
    m = {'diag_n': int(len(d))}
    if not len(d):
        nan = float('nan')
        m.update(late_p50=nan, late_p99=nan, late_p99_worst=nan, late_max=nan,
                 late_p99_over=None, reanchors=None, loop_errors=None)
        return m, None
    col = {k: d[:, 1 + i] for i, k in enumerate(keys)}
    col['_time'] = d[:, 0]
    m.update(
        late_p50=float(np.median(col['tick_lateness_p50_us'])),
        late_p99=float(np.median(col['tick_lateness_p99_us'])),
        late_p99_worst=float(np.max(col['tick_lateness_p99_us'])),
        late_p99_over=int(np.count_nonzero(col['tick_lateness_p99_us'] > target_p99_us)),
        late_max=float(np.max(col['tick_lateness_max_us'])),
        reanchors=int(col['clock_reanchors'][-1]),
        loop_errors=int(col['loop_errors'][-1]))
    return m, col
