# Pipe Seams addon: registers the "Pipe Seams" workbench (run by FreeCAD's GUI at start-up).
# FreeCAD 0.20 executes this file without __file__ and does not keep its globals for
# the methods below, so every method imports what it needs.
import FreeCADGui as Gui


class PipeSeamsWorkbench(Gui.Workbench):
    """Axially aligned seams on the pipe faces of the selected shapes."""

    MenuText = "Pipe Seams"
    ToolTip = "Axially aligned seams on pipe faces (pipeseam), for structured meshing"

    def __init__(self):
        import PipeSeams

        self.__class__.Icon = PipeSeams.icon("PipeSeams")

    def Initialize(self):
        from PipeSeams import gui

        gui.register_commands()
        self.appendToolbar("Pipe Seams", list(gui.COMMANDS))
        self.appendMenu("&Pipe Seams", list(gui.COMMANDS))

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(PipeSeamsWorkbench())
