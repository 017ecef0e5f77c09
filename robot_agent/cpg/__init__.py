"""Seed 001's coordinated Matsuoka central pattern generator and the quadruped walk engine built on it.

- ``matsuoka``: the oscillator of eqs. 1-6 and its exact piecewise-linear integration;
- ``rules``: the paper's parameter rules (beta = a, frequency from tau1 and tau2, amplitude from c);
- ``coordination``: eq. 7's error feedback, the phase estimate of eqs. 8-10, eq. 11 and the inverse map;
- ``attitude``: body pitch and roll from the IMU;
- ``quadruped``: the CPG walk engine (gait kind "cpg"); ``figures``: the paper's figures as PNGs;
- ``contact_phase``: the trot's phase relation from the paw switches (the push test's measure).

A control step's arithmetic (oscillators, coordination, attitude, the feet and their IK) runs in compiled
kernels (sim_field.jit), one call per step; the classes hold the kernels' state in numpy arrays.
"""
