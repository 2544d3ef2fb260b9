# Services on the bus: the interpreter, the editor and the recorder arrive with their issues.
add_subdirectory(monitor)
