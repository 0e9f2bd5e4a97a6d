"""Attitude control laws and their design (flight software).

``gains`` designs the PD gains of the paper's section V.B (Eqs 16-35, with the corrections
of DESIGN §5) and analyses the linear closed loop, continuous and sampled-data;
``gains_cli`` is the ``bench gains`` sub-command. Nothing here imports the plant.
"""
