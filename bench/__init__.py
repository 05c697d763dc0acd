"""bench: a benchmark for optimizing humanoid whole-body movements bootstrapped from
retargeted human demonstrations (iCub, ProMPs, a QP stack of tasks, MuJoCo)."""

from bench import numerics

numerics.pin()  # before anything imports NumPy: the same arithmetic on every AVX2 machine

__version__ = "0.1.0"
