"""Numbers from the paper (Madhushani, Maithripala and Berg, "Feedback Regularization and Geometric
PID Control for Trajectory Tracking of Coupled Mechanical Systems: Hoop Robots on an Inclined
Plane", ACC 2017), without JAX: one source for the core and every plant."""

#: k_p, k_d, k_I of eq. (PIDcontroller), the paper's simulation (Section V).
PAPER_GAINS = (16.0, 7.0, 4.0)
