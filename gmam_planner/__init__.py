"""gmam_planner: prehensile multi-arm manipulation planning (Dobson & Bekris, IROS 2015)."""
__version__ = "0.1.0"
