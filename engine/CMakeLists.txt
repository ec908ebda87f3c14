target_sources(shapedb_engine PRIVATE
  mesh/mesh_builder.cc
  mesh/mesh_reader.cc
  mesh/mesh_stats.cc
  mesh/mesh_writer.cc
  mesh/read_assimp.cc
  mesh/read_obj.cc
  mesh/read_off.cc
  mesh/read_ply.cc
  mesh/read_stl.cc
  mesh/text_scanner.cc
  descriptors/edt.cc
  descriptors/gedt.cc
  descriptors/global_descriptors.cc
  descriptors/local_descriptors.cc
  descriptors/pca.cc
  descriptors/region_descriptors.cc
  descriptors/sampling.cc
  descriptors/spherical_harmonics.cc
  distinction/batch_distinction.cc
  distinction/likelihood.cc
  distinction/metrics.cc
  distinction/pseudo_classes.cc
  distinction/rtd.cc
  distinction/selection.cc
  distinction/vertex_distinction.cc
  pds/descriptor_distance.cc
  pds/features.cc
  pds/ranking.cc
  pds/search.cc
  pds/settings.cc
  classification/classification.cc
  eval/benchmark.cc
  eval/best_matches.cc
  eval/icon.cc
  eval/image.cc
  eval/matrix_io.cc
  eval/precision_recall.cc
  eval/render.cc
  simplify/half_edge_mesh.cc
  simplify/simplify.cc
  generator/primitives.cc
  generator/procedural.cc
  generator/procedural_variants.cc
)

# The PDS descriptor distance is defined to the bit (engine/pds/descriptor_distance.h): no
# fused multiply-adds, whatever -march a build uses.
set_source_files_properties(pds/descriptor_distance.cc pds/search.cc TARGET_DIRECTORY shapedb_engine PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
