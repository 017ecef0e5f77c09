"""Seed 001's biped: analytic leg kinematics (``kinematics``), the four-oscillator walk engine with pitch
and roll feedback (``gait``, gait kind "biped"), its fixed-time speed trial (``trial``) and the figures."""
