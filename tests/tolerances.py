"""The named tolerances of the test suite: how closely each kind of comparison may agree, and why.

Values are absolute in the compared quantity's SI unit unless used as ``rtol``/``rel``.
"""

#: The same formula evaluated in another order (closed form against values worked by hand).
EXACT = 1e-14
#: Two implementations of one model (closed form, Pinocchio's recursive algorithms, MuJoCo's
#: inverse dynamics) on arms of unit scale: double-precision round-off over a few hundred operations.
ROUND_OFF = 1e-12
#: The RK4 step against an adaptive integrator at 1e-12 (its own truncation error is below this).
INTEGRATOR = 1e-11
#: Results through an LU solve of ``[M_P; J_C]`` (conditions up to ~1e3): the law against itself by
#: another route, against eq. (14) with ``J^-1``, or against a fused kernel.
SOLVE = 1e-9
#: The law's torques applied back through forward dynamics (two solves), over random states that
#: come close to singular points; also MuJoCo's sparse inertia against the dense one.
ROUND_TRIP = 1e-7
#: Central finite differences against analytic derivatives; native against MuJoCo over a run.
FINITE_DIFFERENCE = 1e-6
#: Where a long run under exact sensing settles [m or rad].
SETTLED = 1e-5
#: Where a run of a few seconds ends relative to its goal [m or rad].
END_OF_RUN = 1e-4
#: Roots of a polynomial with a triple root (their error goes as eps^(1/3)) [1/s].
TRIPLE_ROOT = 1e-3
#: The law applied back through forward dynamics at random states down to |singularity measure|
#: 1e-3..1e-4, where ``[M_P; J_C]`` is ill-conditioned (relative and absolute).
NEAR_SINGULAR = 1e-6
NEAR_SINGULAR_REL = 1e-5
#: A central difference of the energy with step 1e-6 s against the power balance (relative).
ENERGY_DIFFERENCE = 1e-5
#: Where a simulated point-to-point move puts the tip [m] (the joints settle to 1e-7 rad).
PTP_TIP = 1e-6
