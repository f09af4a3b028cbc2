"""Hole detection in unstructured point clouds (Bendels, Schnabel, Klein 2006): angle, half-disc and shape criteria, coherence filtering, minimum spanning graph and boundary loop extraction.."""
