# Pipe Seams addon: non-GUI initialisation (run by FreeCAD and freecadcmd at start-up).
# Nothing is imported here on purpose: pipeseam and OCP are looked up on first use
# (PipeSeams.pipeseams_core.ensure_pipeseam), so a missing dependency never slows down
# or breaks FreeCAD's start, and is reported when a command is used.
