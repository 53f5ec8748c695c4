"""Experiments reproducing the thesis's figures and tables; each has a --quick mode for CI."""
