"""What a user runs: the `mlct` command line, the Gradio app, stick-figure renders and the gallery."""
