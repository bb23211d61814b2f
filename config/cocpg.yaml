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
