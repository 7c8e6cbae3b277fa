"""In-process training on the core: the TD3 family and its populations (train) and EIPO
(onpolicy); what they write goes through records/."""
