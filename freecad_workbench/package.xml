<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>Pipe Seams</name>
  <description>Axially aligned seams on the pipe faces of the selected shapes (pipes, elbows, fillets, reducers, sweeps), so that FEM meshers (gmsh, Netgen) can build structured, axis-aligned meshes. Uses the pipeseam Python package; needs pipeseam and OCP (the cadquery-ocp wheel) where FreeCAD's Python finds them.</description>
  <version>0.1.0</version>
  <date>2026-12-13</date>
  <maintainer email="">pipeseam developers</maintainer>
  <license>MIT</license>
  <icon>Resources/icons/PipeSeams.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <pythonmin>3.8</pythonmin>
  <tag>mesh</tag>
  <tag>FEM</tag>
  <tag>pipes</tag>
  <content>
    <workbench>
      <name>Pipe Seams</name>
      <classname>PipeSeamsWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>Resources/icons/PipeSeams.svg</icon>
      <freecadmin>0.20.0</freecadmin>
    </workbench>
  </content>
</package>
