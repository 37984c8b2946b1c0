"""The compiled kinematics (affpddl/semattach/kinematics/_ik.c, see affpddl/semattach/kinematics/dls.py); everything
else is in pyproject.toml.  The extension is optional: without a C compiler the package installs and runs the Python
path."""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "affpddl.semattach.kinematics._ik", ["affpddl/semattach/kinematics/_ik.c"],
    # no contraction into fused multiply-adds: the same rounding on every CPU (the answers must not depend on it)
    extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra"],
    optional=True,
)])
