/* The generated type support of api/dds/gyrocal_samples.idl is linked through this library. */
typedef int gyrocal_api_dds_translation_unit;
