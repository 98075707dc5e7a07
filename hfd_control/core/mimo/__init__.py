"""Proxy-based control allocation for any over-actuated LTI plant (thesis Ch. 4-5)."""
