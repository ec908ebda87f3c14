target_sources(shapedb PRIVATE
  codec.cc
  store.cc
  store_check.cc
)
