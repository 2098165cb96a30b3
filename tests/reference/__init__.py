"""Independent reference solvers used only by the tests (they share no code with ``solver/``).

``timoshenko_fe``: free-free Timoshenko / Euler beams by a Legendre p-version Ritz model.
``legendre_plate``: FFFF Mindlin / Kirchhoff plates (optionally on springs) by tensor Legendre Ritz.
``mindlin_fe``: FFFF Mindlin plates by low-order finite elements (MITC4, heterosis), the "FE route".
``static_track``: static direct-stiffness solution of rails on pads on Mindlin slabs on springs.
"""
