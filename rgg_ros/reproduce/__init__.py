"""``rgg reproduce <dataset>``: one resumable pipeline from the data to the table beside the paper's row."""
