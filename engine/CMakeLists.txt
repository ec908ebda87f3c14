target_sources(shapedb PRIVATE
  mesh/mesh_builder.cc
  mesh/mesh_reader.cc
  mesh/mesh_stats.cc
  mesh/mesh_writer.cc
  mesh/read_obj.cc
  mesh/read_off.cc
  mesh/read_ply.cc
  mesh/read_stl.cc
  mesh/text_scanner.cc
  classification/classification.cc
  generator/primitives.cc
  generator/procedural.cc
)
