"""The studies: one package per research question, each above the library and the learning
pipeline, none importing another (docs/studies/)."""
