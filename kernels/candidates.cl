/* candidates.cl - placeholder filled by the recognizer */
