"""Interface layer: figures, the HTML report and the `dmpkit demo` job (matplotlib lives here)."""
