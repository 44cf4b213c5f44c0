# KVLCC2 tanker, 7 m model (scale 1/45.714): the validation profile.
# Particulars and MMG coefficients: Yasukawa & Yoshimura (2015), J Mar Sci Technol 20:37-52,
# tables for KVLCC2 L7. SI units unless the key says otherwise;
# names ending in _dash are non-dimensional (MMG "prime") values.
name: kvlcc2_l7

# principal particulars
L: 7.0              # length between perpendiculars L_pp [m]
B: 1.27             # breadth [m]
d: 0.46             # draught [m]
displacement: 3.27  # ∇ [m³]
x_G: 0.25           # longitudinal centre of gravity, forward of midship [m]
C_b: 0.810          # block coefficient [-] (informational; ∇ is what the model uses)
k_zz_L: 0.25        # yaw radius of gyration / L [-]
rho: 1025.0         # water density [kg/m³]; every force scales with it, so trajectories do not

# added masses and inertia
m_x_dash: 0.022
m_y_dash: 0.223
J_z_dash: 0.011

# hull: surge
R_0_dash: 0.022
X_vv_dash: -0.040
X_vr_dash: 0.002
X_rr_dash: 0.011
X_vvvv_dash: 0.771
# hull: sway
Y_v_dash: -0.315
Y_r_dash: 0.083
Y_vvv_dash: -1.607
Y_vvr_dash: 0.379
Y_vrr_dash: -0.391
Y_rrr_dash: 0.008
# hull: yaw
N_v_dash: -0.137
N_r_dash: -0.049
N_vvv_dash: -0.030
N_vvr_dash: -0.294
N_vrr_dash: 0.055
N_rrr_dash: -0.013

# propeller
D_p: 0.216          # propeller diameter [m]
t_P: 0.220          # thrust deduction [-]
w_P0: 0.40          # wake fraction in straight motion (model scale) [-]
k_0: 0.2931         # K_T = k_0 + k_1 J + k_2 J²
k_1: -0.2753
k_2: -0.1385
C_1: 2.0            # wake change in manoeuvring
C_2_plus: 1.6       # for β_P > 0
C_2_minus: 1.1      # for β_P < 0
x_P_dash: -0.48     # propeller position / L [-]

# rudder
A_R: 0.0539         # rudder area [m²]
H_R: 0.345          # rudder span [m]
t_R: 0.387
a_H: 0.312
x_H_dash: -0.464
x_R_dash: -0.5
gamma_R_minus: 0.395  # flow straightening for β_R < 0
gamma_R_plus: 0.640   # for β_R > 0
l_R_dash: -0.710
epsilon: 1.09
kappa: 0.50
f_alpha: 2.747      # rudder lift gradient [-/rad]

# actuators (model scale)
delta_max_deg: 35.0       # rudder limit [deg]
rudder_rate_deg_s: 15.68  # rudder rate limit [deg/s] (SIMMAN: 2.32 deg/s full scale × √45.714)
n_max_rpm: 1200.0         # propeller revolution limit [rpm] (self-propulsion at 1.179 m/s ≈ 711 rpm)
T_n_s: 1.0                # first-order propeller lag [s]; 0 = instantaneous
cruise_speed: 1.179      # service speed [m/s]: self-propulsion point of the 7 m model (Fn 0.142); scales observations
