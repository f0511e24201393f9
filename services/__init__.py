"""The tplfd services: one thin module per service (vision, learner, planner, robot, recorder)."""

import tplfd  # noqa: F401,E402  (first, before numpy: its one OpenBLAS thread, see tplfd/__init__.py)
