-- fraglam schema 200: one id sequence per kind of document. Measurements, models and studies
-- lived in one `documents` table and so shared one id sequence (measurement 1, model 2, study
-- 3, ...). Each row now also has `kind_id`, its id within its kind, which the API shows and
-- looks up by; every stored row keeps its id (kind_id = id), so every URL and every reference
-- between documents (a study's measurement and model ids) still works. New documents take the
-- next kind_id of their kind (src/service/store.rs, insert_document). Jobs (simulations,
-- comparisons, diagnoses) and sweeps have their own tables and sequences already.

ALTER TABLE documents ADD COLUMN kind_id INTEGER;
UPDATE documents SET kind_id = id;
CREATE UNIQUE INDEX documents_by_kind_id ON documents (kind, kind_id);
