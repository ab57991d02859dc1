"""From BVH clips to the corpus: the skeleton, the BVH reader and rig mappings, the 263-dim features,
captions, `mlct prepare-data` and the corpus loader. Imports nothing else of mlct."""
