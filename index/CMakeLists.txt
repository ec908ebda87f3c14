target_sources(shapedb PRIVATE
  brute_force_index.cc
  cover_tree.cc)
target_sources(shapedb PRIVATE rlist_maintainer.cc exact_lists.cc candidate_index.cc)
