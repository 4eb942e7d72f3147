"""cwc-planner: whole-body motion planning with the closed-form Contact Wrench Cone."""

__version__ = "0.1.0"
