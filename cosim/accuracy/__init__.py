"""How close a co-simulation is to the system it couples.

- ``reference``: the monolithic reference (every kernel solved together) and
  ``coupling_error``;
- ``kernel_loop``: a loop's co-simulation computed on its kernels, bitwise the FMUs';
- ``richardson``: the coupling error estimated by step halving where no reference exists;
- ``coupling_error``: the coupling-error study (``cosim study SCENARIO``: error against
  communication step for every coupling algorithm), not to be confused with the
  robustness studies of ``cosim.studies``.
"""
