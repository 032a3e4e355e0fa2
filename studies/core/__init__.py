"""What every campaign runs on: the run loop (runner), the campaign parameter records
(parameters), the campaign registry (campaigns), the YADE host (yade_host), file locks
(filelock) and the self-contained report page (report_page)."""
