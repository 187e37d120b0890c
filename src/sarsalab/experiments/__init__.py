"""The thesis's experiments, one module per chapter (chapter2, chapter4, chapter5: which runs
each table or figure needs, and one run), and what runs them: a resumable results store,
parallel sweeps and progress output."""
