"""Minimum-fuel control of one elastic mode
=========================================

The bang-off-bang plan of one elastic mode (report Ch. V.3, App. D) for
``omega = 2 rad/s``, initial state ``[xi(0), xi'(0)] = [0.1, 0.3]``, bound
``|N| <= Nhat = 1`` and final time ``T = 5 s`` (the quick start's
``imsc-opt minfuel --omega 2 --x0 0.1 0.3 --bound 1 --horizon 5``).

The plan is closed form; its trajectory is propagated exactly arc by arc
(:meth:`imsc_opt.minfuel.plan.Plan.state`).  On the state plane ``(xi, xi'/w)`` a
coast is a circle about the origin and a stroke at level ``+-Nhat`` a circle about
``+-Nhat/w^2`` (5.80-5.81).  The script prints the plan's fuel against the infimum
``r0 w`` (5.97) and its terminal error, then draws both views.

Run it with::

    python examples/plot_elastic_plan.py
"""

import matplotlib.pyplot as plt
import numpy as np

from imsc_opt.minfuel import elastic_plan

omega, x0, bound, horizon = 2.0, (0.1, 0.3), 1.0, 5.0
plan = elastic_plan(x0, omega, bound, horizon)
r0 = np.hypot(x0[0], x0[1] / omega)
print(f"{plan.strokes} strokes, fuel {plan.fuel:.6f} (infimum r0 w = {r0 * omega:.6f}), "
      f"at rest at {plan.final_time:.5f} s, terminal error {plan.terminal_error:.2e}")

t = np.linspace(0.0, horizon, 4001)
x = plan.state(t)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 4))
ax1.plot(x[:, 0], x[:, 1] / omega)
ax1.plot([x0[0]], [x0[1] / omega], "o", label="initial state")
ax1.plot([0.0], [0.0], "k+", label="rest")
ax1.set_xlabel("xi")
ax1.set_ylabel("xi' / omega")
ax1.set_aspect("equal")
ax1.legend()
ax1.set_title("state plane")
ax2.step(t, plan.control(t), where="post")
ax2.set_xlabel("t (s)")
ax2.set_ylabel("N(t)")
ax2.set_title(f"control: {plan.strokes} strokes")
fig.tight_layout()
plt.show()
