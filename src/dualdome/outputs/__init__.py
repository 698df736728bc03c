"""What a run leaves for people and other programs, read from its log: the report page
(``report``), the Tacview replay (``tacview``), the CSV export (``export``) and the PNG
helpers of the study pages (``figures``)."""
