"""What every layer leans on and no user calls: worker processes and signals (`processes`), the one
executor every command fans out through (`executor`), lazily imported public names (`lazy`), the
terminal (`console`), the figure styles (`styles`), safe names (`names`), the shipped scenarios and
campaigns (`shipped`) and the version (`version`). Nothing here imports a layer above it."""
