"""Hole-filling evaluation of recordings, the closed loop and the demo."""
