"""What a command does, built from the layers below: `stewart run` (`runner`), `stewart check`
(`checks`), the figures of a run (`plots`), `--set` overrides (`overrides`) and the input files'
reference (`schema_docs`). The command line (`stewart.cli`) parses arguments and calls these."""
