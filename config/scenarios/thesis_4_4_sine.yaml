# Thesis §4.4, case (b): 3-input, 1-output plant of eq. (4.31) with d = 100 sin(2π t) on
# the first input channel (G_d = G(:, 1)). Run: python -m hfd_control.mimo --scenario <this file>
name: thesis_4_4_sine
plant:
  kind: lti                 # generic over-actuated LTI plant (not the HFD)
  # eq. (4.31) as printed. (Its det(sI − A) is s² + 0.607 s + 0.0315; eq. (4.32) prints
  # 0.1098, which needs A[0][1] = +0.094. N, D, Π, Ψ, β do not depend on it — the
  # denominator cancels in G_p⁻¹ G_r.)
  A: [[-0.157, -0.094], [-0.416, -0.45]]
  B: [[0.87, 0.253, 0.743], [0.39, 0.354, 0.65]]
  C: [[0, 1]]
  D: [[0, 0, 0]]
  R: [100, 1, 1]            # energy weight of eq. (4.5), diag(100, 1, 1) as in [68]; a list is
                            # the diagonal, a nested list the full symmetric matrix
  disturbance_input: u1     # G_d = G(:, 1); or give Bd: [[..], [..]] and Dd: [[..]]
disturbance:
  kind: sine                # step: amplitude for t >= 0; sine: amplitude sin(2π f t)
  amplitude: 100.0
  frequency_hz: 1.0
run:
  dt_s: 1.0e-4              # sample time (H_fb has poles up to ~1.8e3 rad/s)
  duration_s: 100.0         # the thesis does not state its horizon
  steady_window_s: 10.0     # P_1..P_n, P_total: means over the last 10 s
nominal:
  kind: lqg                 # designed here ([68]'s LQG is not printed): discrete LQR on
                            # [x; ∫y] + Kalman predictor, on the ZOH plant
  inputs: [u1, u2]          # like [68]'s LQG (thesis Table 4.1: P3 = 0 without allocation)
  q_y: 0.01                 # weight on y²
  q_i: 0.001                # weight on (∫y)²
  r: [1.0, 1.0]             # weights on u1, u2 (performance design, not the energy R)
  process_noise: 1.0        # variance through the disturbance input
  state_noise: 1.0e-3
  measurement_noise: 1.0
allocator:
  smb:
    kz: 0.5                 # K_z of eq. (1.15); the loop with this LQG is unstable above ~1
  pb:
    prefilter_order: 3      # Ψ0⁻¹: 3rd-order Butterworth, 10 Hz (§4.4)
    prefilter_cutoff_hz: 10.0
    omega0_hz: 1.0          # W_d, eq. (4.37): ω0 = 2π rad/s
    zeta: 1.0e-4            # thesis 0.1; see README "Thesis Ch. 4-5" (H∞ weights)
    epsilon: 1.0e-5         # [rad/s]
    wv_low_hz: 50.0         # W_v, eq. (4.38): ω1 = 100π, ω2 = 1000π rad/s
    wv_high_hz: 500.0
    wv_gain: 0.1            # κ W_v; thesis 1 (see README)
    measurement_weight: 1.0e-3   # ρ, the regularising noise on u_D in the H∞ problem
    gamma_margin: 1.05      # central controller at 1.05 × the optimal γ
