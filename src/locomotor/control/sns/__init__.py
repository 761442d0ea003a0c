"""Synthetic-nervous-system walker of Drosophibot (SPEC C2), built from the neural engine."""
