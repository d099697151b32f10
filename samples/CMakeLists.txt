# samples: the viewer and the embedding sample live here (issue 5)
