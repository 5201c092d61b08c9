"""The AUV plant: eqs. (1)-(3), fixed-step RK4, disturbances (numpy only)."""
