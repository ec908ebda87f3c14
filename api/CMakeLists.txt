target_sources(shapedb PRIVATE
  applications.cc
  checker.cc
  database.cc
  database_cross_validation.cc
  database_eval.cc
  database_import.cc
  database_query.cc
  database_write.cc
  descriptor_build.cc
  distinction_build.cc
  eval.cc
  eval_methods.cc
  feature_index.cc
  maintained_distinction.cc
  status.cc
  surface_distinction.cc
)
