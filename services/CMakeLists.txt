# Services on the bus: the console monitor, the interpreter; the editor and recorder come later.
add_subdirectory(monitor)
if(TARGET tbt::interp AND TARGET tbt::examples_db)
  add_subdirectory(interpreter)
endif()
