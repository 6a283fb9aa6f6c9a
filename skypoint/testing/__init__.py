"""Test and benchmark helpers shipped with the package (as Mitsuba ships its
chi2 test): the Radiance harness (radiance), synthetic points with a mesh ID
reference (points_synthetic) and the coverage rule in numpy (coverage)."""
