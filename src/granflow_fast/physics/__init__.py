"""Compiled physics kernels: constant friction (Sect. 3) and μ(I) characteristics (Sect. 4)."""
