# Parameters of the COCPG generator node (node name: cocpg).
# Model parameters: meaning, unit and allowed range in docs/MODEL.md ("Parameters");
# these defaults give a natural gait at 0.9 strides/s: hip about -12..+30 deg,
# knee about 0..68 deg, hip extension 64 % of the stride, hips in anti-phase.
cocpg:
  ros__parameters:
    omega: 0.9      # stride frequency (Hz)
    d11: 0.0785     # hip amplitude scale (hip = x1 / d11 + p1); larger = smaller steps
    d22: 0.0168     # knee scale (inside the knee map); larger = less knee flexion
    p1: 6.1         # hip offset (deg)
    p3: 0.0         # knee offset (deg)
    a: 5.0          # cardioid shape (Eq. 7)
    b: 15.0         # cardioid shape: time ratio (b > 0: extension longer than flexion)
    c: -4.0         # cardioid shape (Eq. 7)
    gamma: 0.02     # convergence rate to the cycle
    sigma: -2.0     # hip coupling (negative: left and right hips in anti-phase)
    theta: 2.4      # knee map constant (Eq. 26)
    k: 0.64         # oscillator gain (Eq. 23)
    # Per-leg trims for asymmetric wearers (cocpg fit sets them where the data asks for it):
    # hip = gain * x / d11 + p1 + offset, knee = gain * (Eq. 27 square) + p3 + offset.
    right_hip_gain: 1.0       # amplitude factor (0.5..2)
    left_hip_gain: 1.0
    right_knee_gain: 1.0
    left_knee_gain: 1.0
    right_hip_offset: 0.0     # deg (-20..20), added to p1
    left_hip_offset: 0.0
    right_knee_offset: 0.0    # deg (-20..20), added to p3
    left_knee_offset: 0.0

    # Node parameters (docs/NODE.md).
    rate_hz: 1000              # samples per second (read-only, 100..2000)
    joint_names: [right_hip, left_hip, right_knee, left_knee]   # read-only
    transition_time: 1.0       # s: ramps and cross-fades of every change, reset, perturb, enable
    max_velocity: [8.0, 8.0, 14.0, 14.0]           # rad/s per joint (hips, knees)
    max_acceleration: [150.0, 150.0, 400.0, 400.0]  # rad/s^2 per joint
    # [lower, upper] per joint in rad: hips -35..60 deg, knees -5..90 deg.
    position_limits: [-0.6109, 1.0472, -0.6109, 1.0472, -0.0873, 1.5708, -0.0873, 1.5708]
    standing_pose: [0.0, 0.0, 2.0, 2.0]            # deg, held when disabled
    perturbation: [1.0, 0.0, 0.0, 0.0]             # model coordinates, added by ~/perturb
    publish_forward_command: false                 # also ~/commands (Float64MultiArray)
    start_enabled: true        # blend from the standing pose into the gait at start
    realtime_priority: 0       # SCHED_FIFO priority of the sample thread (0: normal; read-only)
    start_pose: standing       # or measured: start from the pose on /daq/joint_states (read-only)
    allow_widening_limits: false  # live limit changes may only narrow (true: bench work; read-only)
    # Controller-ready output (docs/NODE.md, "With ros2_control"); all read-only.
    publish_reference: true    # ~/reference and ~/phase per sample (false: lean, batches)
    trajectory.enabled: false  # ~/trajectory: the reference's next horizon_s (JointTrajectory)
    trajectory.rate_hz: 100    # Hz: messages per second (divides rate_hz)
    trajectory.horizon_s: 0.2  # s: how far each message reaches beyond its first point
    trajectory.step_s: 0.01    # s: spacing of the points (whole samples)

    # Sync with the wearer (docs/NODE.md, "Sync with the wearer"): lock omega and the phase
    # to the measured hip on /daq/joint_states.  All live; ranges in each descriptor.
    sync.enabled: false            # follow the wearer (true) or run at omega (false)
    sync.joint: right_hip          # anchoring hip: right_hip or left_hip (its max flexion)
    sync.both_hips: true           # gait events from both hips (16 per stride), not one (8)
    sync.timeout: 0.2              # s without a valid (or with a frozen) sample: run free
    sync.frequency_gain: 0.03      # share of the way to the measured stride frequency per event
    sync.phase_gain: 0.3           # share of the phase error paid at each gait event
    sync.omega_min: 0.3            # Hz, lowest frequency the sync may set
    sync.omega_max: 2.0            # Hz, highest
    sync.max_omega_rate: 2.0       # Hz/s, largest rate of change of omega under sync
    sync.max_phase_correction: 0.1  # omega within +-this share of the cadence estimate
    sync.phase_offset: 0.0         # strides: generator phase wanted at the hip maximum
    sync.hysteresis: 4.0           # deg: Schmitt band on each hip's midline
    sync.acquire_slowdown: 0.1     # until the first lock: largest slowdown to wait for the wearer
    sync.event_gate: 0.15          # strides: an event farther from the phase estimate is an outlier
    sync.rephase_above: 0.1        # strides: until the first lock, a larger error is cross-faded out at once
    sync.backlog: 3.0              # s of measurements kept while off, that enabling starts from (0: none)
    sync.rest_pose: measured       # while the wearer stands: rest at the measured pose, or standing
    sync.free_run_s: 0.5           # s: a loss of measurement while walking runs free this long, then rests
    sync.start_band: 10.0          # deg: a start: the hips' difference beyond this, one side then the other
    sync.rest_range: 4.0           # deg: a stop: the hips move less than this within 0.4 s

    # Output map (docs/MODEL.md, "The harmonic output map"; docs/NODE.md).  harmonic: each
    # joint a Fourier series [c0, a1, b1, ..., aK, bK] (deg) of its leg oscillator's phase,
    # read from the state; these are the population default (Schwartz et al. 2008) at
    # 0.9 Hz, following cadence.  paper: Eqs. 21-27 with d11, d22, p1, p3, theta and trims.
    output_map: harmonic
    harmonic.right_hip: [18.3125, 17.9138, 9.9819, 0.951, -3.285, -1.4138, -0.7458, 0.1072, 0.0579, 0.3069, -0.2005, 0.0694, -0.0672]
    harmonic.left_hip: [18.3125, 17.9138, 9.9819, 0.951, -3.285, -1.4138, -0.7458, 0.1072, 0.0579, 0.3069, -0.2005, 0.0694, -0.0672]
    harmonic.right_knee: [22.3648, 9.88, -15.9666, -9.5441, -11.4429, -3.7303, -2.3287, 0.3964, -0.8508, 0.6561, -0.5997, 0.1077, -0.2028]
    harmonic.left_knee: [22.3648, 9.88, -15.9666, -9.5441, -11.4429, -3.7303, -2.3287, 0.3964, -0.8508, 0.6561, -0.5997, 0.1077, -0.2028]
    harmonic.cadence: 0.9          # Hz: where the coefficients hold
    harmonic.follow_cadence: 1.0   # share of the population's change with speed (0..1)
