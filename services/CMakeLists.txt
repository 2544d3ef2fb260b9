# Services on the bus: the console monitor, the interpreter; the editor and recorder come later.
add_subdirectory(monitor)
add_subdirectory(interpreter)
add_subdirectory(editor)
add_subdirectory(recorder)
add_subdirectory(analyze)
add_subdirectory(foxglove)
