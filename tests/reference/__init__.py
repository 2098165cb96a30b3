"""Independent reference solvers used only by the tests (they share no code with ``solver/``).

``timoshenko_fe``: free-free Timoshenko / Euler beams by a Legendre p-version Ritz model.
``legendre_plate``: FFFF Mindlin / Kirchhoff plates (optionally on springs) by tensor Legendre Ritz.
"""
