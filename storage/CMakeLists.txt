target_sources(shapedb_storage PRIVATE
  codec.cc
  descriptor_codec.cc
  distinction_codec.cc
  store.cc
  store_check.cc
  store_check_descriptors.cc
  store_check_distinction.cc
  store_records.cc
  rlist_merge.cc
)
