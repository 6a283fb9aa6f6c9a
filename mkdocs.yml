# The method, one page per stage: bash scripts/docs.sh builds it (strict:
# a broken internal link or anchor fails). The user's guide is README.md.
site_name: skypoint
site_description: City meshes lit by the sun and the whole CIE sky with shadows, stored as a point database and played back fast
docs_dir: docs
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Sky: sky.md
  - Visibility: visibility.md
  - LOD: lod.md
  - Interreflection: interreflection.md
  - Point database: database.md
  - Relighting: relight.md
  - Reliability: reliability.md
  - Colouring on a cluster: farm.md
  - Point playback: playback.md
  - Sunlight hours: sunhours.md
  - City scale: scale.md
  - Validation: validation.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Input files: formats.md
  - Command line: cli.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - toc:
      permalink: false
  - tables
  - attr_list      # explicit heading ids: the anchors the code's comments link
