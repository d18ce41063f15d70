"""CasADi's functions under NumPy's names: the array namespace of :func:`workbench.physics.laws.symbolic`.

Each name is the CasADi function with NumPy's meaning, for ``SX``, ``MX``, ``DM``
and floats: ``maximum``/``minimum`` are ``fmax``/``fmin``, ``abs`` is ``fabs``,
``arctan`` is ``atan``.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["abs", "arctan", "exp", "log1p", "maximum", "minimum", "sign", "tanh"]

tanh = ca.tanh
arctan = ca.atan
exp = ca.exp
log1p = ca.log1p
abs = ca.fabs  # noqa: A001 - NumPy's name, what the laws call
maximum = ca.fmax
minimum = ca.fmin
sign = ca.sign
