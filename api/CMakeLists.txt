target_sources(shapedb PRIVATE
  database.cc
  database_descriptors.cc
  database_distinction.cc
  database_eval.cc
  eval.cc
  database_import.cc
  status.cc
)
