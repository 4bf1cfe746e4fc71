"""Exports of a mount for system simulation: a stiffness table over frequency and amplitude
(`table`), Nastran's frequency-dependent bushing cards of that table (`nastran`), linear
state-space models fitted to the complex stiffness (`statespace`), and an FMI 2.0 FMU of the
nonlinear LP model for co-simulation and model exchange (`fmu`, C generated from `equations`).

Like the core, these modules take SI values and return frozen dataclasses; they never print or
exit. The FMU builder writes files (it has to compile), and only into a folder it is given.
"""
