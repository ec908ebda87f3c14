target_sources(shapedb_index PRIVATE
  brute_force_index.cc
  cover_tree.cc)
target_sources(shapedb_index PRIVATE rlist_maintainer.cc exact_lists.cc approximate_lists.cc candidate_index.cc)

# The candidate index's distances are fixed sums whatever the layout (index/candidate_index.h):
# no fused multiply-adds, whatever -march a build uses.
set_source_files_properties(candidate_index.cc TARGET_DIRECTORY shapedb_index PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
