"""Files our commands write: strict JSON-lines records (`json_lines`) and a command's JSON result
with the record of what made it (`json_output`)."""
