"""The tplfd services: one thin module per service (vision, learner, planner, robot, recorder)."""
