"""Derive the numbers written into prox1.xml (run: python models/prox1/derive.py).

Inputs are the paper's Table XVII total inertia and Table X wheel sizing plus the stated
assumptions below; outputs are the hub centre of mass and hub inertia that make the *total*
(hub + three wheel rotors) inertia about the system centre of mass equal Table XVII, with the
system centre of mass at the bus frame origin. tests/test_model.py checks the compiled model
against Table XVII independently of this script.
"""

import numpy as np

# Paper Table XVII (R3/Prox-1 principal moments of inertia), kg m^2.
I_TOTAL_KGM2 = np.diag([3.78, 3.80, 1.21])
# Assumption: total mass 70 kg (the paper's 50-100 kg class).
M_TOTAL_KG = 70.0
# Wheel rotors (assumptions sized from Table X): 0.1 N m s at 6000 rpm.
H_MAX_NMS = 0.1
W_MAX_RADPS = 6000.0 * 2.0 * np.pi / 60.0
M_ROTOR_KG = 0.3
T_ROTOR_M = 0.02  # rotor thickness along its spin axis
P_ROTOR_M = 0.10 * np.eye(3)  # rotor centres on the bus axes, 0.1 m from the origin


def main() -> None:
    j_spin = H_MAX_NMS / W_MAX_RADPS
    r_rotor = np.sqrt(2.0 * j_spin / M_ROTOR_KG)  # solid disc: J = m r^2 / 2
    j_trans = M_ROTOR_KG * (3.0 * r_rotor**2 + T_ROTOR_M**2) / 12.0
    m_hub = M_TOTAL_KG - 3.0 * M_ROTOR_KG
    c_hub = -M_ROTOR_KG * P_ROTOR_M.sum(axis=0) / m_hub  # system CoM at the origin

    def parallel(m, p):
        return m * (p @ p * np.eye(3) - np.outer(p, p))

    i_rest = parallel(m_hub, c_hub)
    for k in range(3):
        axis = np.eye(3)[k]
        i_rotor = j_trans * np.eye(3) + (j_spin - j_trans) * np.outer(axis, axis)
        i_rest += i_rotor + parallel(M_ROTOR_KG, P_ROTOR_M[k])
    i_hub = I_TOTAL_KGM2 - i_rest
    np.set_printoptions(precision=12, suppress=False)
    print(f"rotor spin inertia      {j_spin:.9e} kg m^2 (radius {r_rotor:.5f} m)")
    print(f"rotor transverse inertia {j_trans:.9e} kg m^2")
    print(f"hub mass                {m_hub:.6f} kg")
    print(f"hub CoM (bus frame)     {' '.join(f'{x:.12g}' for x in c_hub)} m")
    full = [i_hub[0, 0], i_hub[1, 1], i_hub[2, 2], i_hub[0, 1], i_hub[0, 2], i_hub[1, 2]]
    print(f"hub fullinertia         {' '.join(f'{x:.12g}' for x in full)}")
    print(f"hub principal moments   {np.linalg.eigvalsh(i_hub)}")


if __name__ == "__main__":
    main()
